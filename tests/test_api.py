"""The Python API: the docstrings' examples run (doctest), and each function's result is the data
its command writes."""

import doctest
import importlib
import math
import subprocess
import sys

import pytest
from conftest import PAPER


@pytest.mark.parametrize(
    "module",
    [
        "mpc_depth",
        "mpc_depth.api",
        "mpc_depth.api.runs",
        "mpc_depth.api.checks",
        "mpc_depth.api.sweeps",
        "mpc_depth.analysis.stability",
        "mpc_depth.output.shipped",
    ],
)
def test_docstring_examples(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0
    if module in ("mpc_depth", "mpc_depth.api", "mpc_depth.api.runs", "mpc_depth.api.checks", "mpc_depth.api.sweeps"):
        assert result.attempted >= 3


def test_exports():
    import mpc_depth
    import mpc_depth.analysis.stability  # noqa: F401  # the modules' names are not the functions'
    import mpc_depth.studies.reproduce  # noqa: F401  # imported for its side effect on the package
    import mpc_depth.studies.sweep  # noqa: F401  # imported for its side effect on the package
    import mpc_depth.studies.tune  # noqa: F401  # imported for its side effect on the package

    for name in ("run", "sweep", "tune", "compare_solvers", "stability", "reproduce"):
        fn = getattr(mpc_depth, name)
        assert callable(fn) and fn.__module__ in (
            "mpc_depth.api.runs",
            "mpc_depth.api.checks",
            "mpc_depth.api.sweeps",
        ), name
        assert "Examples" in fn.__doc__ and "Parameters" in fn.__doc__ and "Returns" in fn.__doc__
    from mpc_depth.studies.sweep import load_sweep  # the module is still there

    assert callable(load_sweep)


def test_run_writes_what_the_command_writes(tmp_path):
    import mpc_depth

    result = mpc_depth.run(PAPER / "step.yaml", out=tmp_path / "r", seed=5, overrides=["controller.beta=0.001"])
    written = {p.name for p in (tmp_path / "r").iterdir()} - {".mpc-depth.lock"}  # the folder's lock (results.py)
    assert written == {"metrics.csv", "trajectory.csv", "run.json"}
    assert result.seed == 5 and result.rows[1]["beta"] == 0.001
    from mpc_depth.errors import ScenarioError

    with pytest.raises(ScenarioError, match="betaa"):
        mpc_depth.run(PAPER / "step.yaml", overrides=["controller.betaa=1"])


def test_sweep_takes_a_scenario_object_and_writes_nothing_without_out(tmp_path, monkeypatch):
    import mpc_depth

    monkeypatch.chdir(tmp_path)
    sc = mpc_depth.load_scenario(PAPER / "sine.yaml")
    res = mpc_depth.sweep(sc, grid={"controller.beta": [0.0, 1e-3]}, seeds=2)
    assert list(tmp_path.iterdir()) == [] and res.out_dir is None
    assert [r["seed_index"] for r in res.rows] == [0, 1, 0, 1]
    assert all(isinstance(r["energy"], float) and r["status"] == "ok" for r in res.rows)
    assert res.rows[0]["energy"] != res.rows[1]["energy"]  # two draws of the noise
    assert len(res.summary) == 2 and res.knee is not None and res.knee["knee"] is True
    assert math.isnan(res.rows[0]["solve_time_median_us"])


def test_sweep_of_a_sweep_file_refuses_grid_options():
    import mpc_depth
    from mpc_depth.errors import ArgumentError

    with pytest.raises(ArgumentError, match="sweep file"):
        mpc_depth.sweep(PAPER.parent / "sweeps" / "alpha_beta.yaml", seeds=2)


def test_stability_and_compare_results():
    import mpc_depth

    grid = mpc_depth.stability(alphas="0.01:0.5:3", betas="0,log:-5:-2:4")
    assert grid.full_loop_radius.shape == (3, 5) and len(grid.rows) == 15 and grid.stable
    cmp = mpc_depth.compare_solvers(
        PAPER / "step.yaml", ["closed", "daqp"], tol=1e-6, overrides=["compare={energy: {}}", "baseline=energy"]
    )
    assert cmp.agree and [r["solver"] for r in cmp.rows] == ["daqp", "closed"]


def test_library_inputs_are_checked_with_what_was_found():
    """One FIELD=VALUE text is one override, not a sequence of characters; a seed the scenario file
    would refuse is refused before any run, with what was given."""
    import mpc_depth

    step = mpc_depth.paper_scenario("step")
    one = mpc_depth.run(step, overrides="noise.std=0", seed=3)
    assert one.rows[0]["noise_std"] == 0.0
    listed = mpc_depth.run(step, overrides=["noise.std=0"], seed=3)
    assert [r["energy"] for r in one.rows] == [r["energy"] for r in listed.rows]
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match=f"seed: expected a non-negative integer.*found {bad!r}"):
            mpc_depth.run(step, seed=bad)
    with pytest.raises(TypeError, match="overrides: expected FIELD=VALUE texts; found 3 \\(int\\)"):
        mpc_depth.run(step, overrides=[3])


OLD_PATHS = [
    ("mpc_depth.scenario", "load_scenario", "mpc_depth.config"),
    ("mpc_depth.loopcore", "plant_step", "mpc_depth.kernel"),
    ("mpc_depth.qp", "build_qp", "mpc_depth.control.qp"),
    ("mpc_depth.solvers", "make_backend", "mpc_depth.control.solvers"),
    ("mpc_depth.solvers.daqp_", "DAQPBackend", "mpc_depth.control.solvers.daqp_"),
    ("mpc_depth.simulate", "run_loop", "mpc_depth.loop.simulate"),
    ("mpc_depth.results", "write_run", "mpc_depth.output.results"),
    ("mpc_depth.api_sweeps", "sweep", "mpc_depth.api.sweeps"),
]


@pytest.mark.parametrize("old,name,new", OLD_PATHS)
def test_old_import_paths_work_for_one_release_with_a_warning(old, name, new):
    """The 0.1 module paths give the module at its new path (the same object) and a DeprecationWarning."""
    code = (
        f"import warnings, importlib; warnings.simplefilter('always')\n"
        f"with warnings.catch_warnings(record=True) as seen:\n"
        f"    from {old} import {name} as thing\n"
        f"assert thing is getattr(importlib.import_module({new!r}), {name!r})\n"
        f"assert importlib.import_module({old!r}) is importlib.import_module({new!r})\n"
        f"print([str(w.message) for w in seen if w.category is DeprecationWarning])"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert f"{old} moved to {new}" in res.stdout


def test_the_api_functions_are_not_modules():
    """`mpc_depth.sweep` (and tune, frontier, stability, reproduce) is the function, whatever is imported."""
    code = (
        "import mpc_depth, types, mpc_depth.studies.sweep, mpc_depth.studies.tune, mpc_depth.studies.frontier, "
        "mpc_depth.analysis.stability, mpc_depth.studies.reproduce\n"
        "print([n for n in ('sweep', 'tune', 'frontier', 'stability', 'reproduce') "
        "if isinstance(getattr(mpc_depth, n), types.ModuleType) or not callable(getattr(mpc_depth, n))])"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stderr + res.stdout


def test_old_modules_as_attributes_of_the_package():
    """`mpc_depth.qp` (a 0.1 module, loaded with the package then) is the module at its new path."""
    code = (
        "import warnings, mpc_depth, mpc_depth.control.qp as new\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    warnings.simplefilter('always')\n"
        "    assert mpc_depth.qp is new\n"
        "print(any('mpc_depth.qp moved to mpc_depth.control.qp' in str(w.message) for w in seen))\n"
        "try:\n"
        "    mpc_depth.nosuch\n"
        "except AttributeError as exc:\n"
        "    print(exc)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[:2] == ["True", "module 'mpc_depth' has no attribute 'nosuch'"]


def test_an_old_path_leaves_the_module_reloadable():
    """Importing a 0.1 path gives the module at its new path without taking over its spec."""
    code = (
        "import importlib, warnings; warnings.simplefilter('ignore')\n"
        "import mpc_depth.loop.batch as batch\n"
        "import mpc_depth.batch\n"
        "batch.Case = None\n"
        "importlib.reload(batch)\n"
        "print(batch.__spec__.name, batch.Case.__name__)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "mpc_depth.loop.batch Case"


def test_sweep_rows_are_read_before_the_call_returns(tmp_path, monkeypatch):
    """The rows survive moving the out folder or changing the working directory after the call."""
    import mpc_depth

    monkeypatch.chdir(tmp_path)
    over = [
        "duration=2.0",
        "reference.levels=[[0.0, 1.0]]",
        "metrics.error_window=[0.0, 2.0]",
        "metrics.steady_windows=[]",
    ]
    res = mpc_depth.sweep(PAPER / "step.yaml", grid={"controller.beta": [0.0, 1e-4]}, overrides=over, out="o1")
    (tmp_path / "o1").rename(tmp_path / "moved")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    assert [r["controller.beta"] for r in res.rows] == [0.0, 1e-4]
