#!/bin/sh
# Install SUMO 1.28.0 from PyPI (`eclipse-sumo`) into sumo/.venv, next to this
# script, unless it is already there. Idempotent; concurrent callers wait on a
# lock so that parallel tests do not race on the install.
# Prints the path of the sumo binary on success.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
venv="$here/.venv"
version="${CAVSIM_SUMO_VERSION:-1.28.0}"
python="${PYTHON:-python3}"

find_bin() {
    # the real binary inside the package, not the python entry-point wrapper
    for p in "$venv"/lib/python*/site-packages/sumo/bin/sumo; do
        if [ -x "$p" ]; then echo "$p"; return 0; fi
    done
    return 1
}

if bin=$(find_bin); then echo "$bin"; exit 0; fi

command -v "$python" >/dev/null 2>&1 || {
    echo "install.sh: cannot install SUMO: no $python found (install Python 3 or SUMO itself)" >&2
    exit 1
}

lock="$here/.install.lock"
install_it() {
    if find_bin >/dev/null; then return 0; fi
    echo "install.sh: installing eclipse-sumo==$version from PyPI into $venv (about 530 MB; 20-60 s)" >&2
    # a half-finished earlier attempt has no binary: start over
    rm -rf "$venv"
    "$python" -m venv "$venv" >&2 || {
        rm -rf "$venv"; echo "install.sh: cannot create a venv with $python (Debian: apt-get install python3-venv)" >&2; exit 1; }
    # pip's own lines (collecting, downloading with its size, installing) are the progress
    "$venv/bin/python" -m pip install --disable-pip-version-check --progress-bar off "eclipse-sumo==$version" >&2 || {
        rm -rf "$venv"; echo "install.sh: pip could not install eclipse-sumo==$version" >&2; exit 1; }
}

if command -v flock >/dev/null 2>&1; then
    (
        flock -n 9 || { echo "install.sh: another install is running; waiting for it" >&2; flock 9; }
        install_it
    ) 9>"$lock"
else
    # no flock: a mkdir lock, waited on for up to 10 minutes
    n=0
    until mkdir "$lock.d" 2>/dev/null; do
        n=$((n + 1)); [ $n -gt 600 ] && { echo "install.sh: lock $lock.d held for 10 min" >&2; exit 1; }
        sleep 1
    done
    trap 'rmdir "$lock.d"' EXIT
    install_it
fi

bin=$(find_bin) || { echo "install.sh: eclipse-sumo installed but no sumo binary found in $venv" >&2; exit 1; }
echo "$bin"
