"""The README's Python example runs as written, from the repository root."""

import os
import re

from conftest import REPO


def test_readme_python_example_runs():
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Python") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    here = os.getcwd()
    os.chdir(REPO)
    try:
        scope = {}
        exec(compile(code, "README.md", "exec"), scope)
    finally:
        os.chdir(here)
    assert scope["obs"].shape == (2, 4)
    assert scope["r"].summary["seed"] == 3
    assert len(scope["df"]) > 0
