"""cavsim from Python: scenario runs with NumPy/pandas results, a stepping
simulation whose CAVs can be driven from outside, and Gymnasium
environments for CAV control (``cavsim/Ring-v0``, ``cavsim/Platoon-v0``).

The simulator is the same Rust library as the ``cavsim`` command line: a
scenario (a path, TOML text or a dict of the scenario file's schema) is
validated by the same code, and a bad key raises :class:`ScenarioError`
with the CLI's message.
"""

from ._cavsim import ScenarioError, __version__
from ._api import RunResult, Sim, Trajectories, check, load_scenario, run
from .commands import calibrate, command, design, spectra, sweep

__all__ = [
    "ScenarioError",
    "RunResult",
    "Sim",
    "Trajectories",
    "calibrate",
    "check",
    "command",
    "design",
    "spectra",
    "sweep",
    "load_scenario",
    "run",
    "__version__",
]

try:  # the environments, registered when Gymnasium is installed
    import gymnasium as _gym  # noqa: F401
except ImportError:  # pragma: no cover - gymnasium is optional
    pass
else:
    from .envs import register_envs as _register

    _register()
