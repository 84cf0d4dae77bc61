"""mpc-depth: energy-aware model predictive control of an AUV's depth.

The library in one import; numerical modules load no solver and no plotting library until used:

    from mpc_depth import load_scenario, run_scenario
    result = run_scenario(load_scenario("configs/paper/step.yaml"))
    result.rows  # one metrics row per controller variant
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mpc-depth")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0+unknown"


def __getattr__(name: str):
    if name == "load_scenario":
        from .scenario import load_scenario

        return load_scenario
    if name == "run_scenario":
        from .experiment import run_scenario

        return run_scenario
    raise AttributeError(f"module 'mpc_depth' has no attribute {name!r}")


__all__ = ["load_scenario", "run_scenario", "__version__"]
