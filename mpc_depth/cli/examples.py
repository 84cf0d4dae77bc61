"""The Examples block at the end of each command's --help: command lines a user can paste, each
with what it does (tests/test_cli_help.py parses every one against its command's options)."""

from __future__ import annotations

EXAMPLES: dict[str, list[tuple[str, str]]] = {
    "run": [
        ("mpc-depth run configs/paper/step.yaml", "the paper's step comparison (Table 3)"),
        (
            "mpc-depth run configs/paper/sine.yaml --set controller.beta=1e-3 --plot --out runs/sine",
            "one weight changed, with the trajectory figure",
        ),
        ("mpc-depth run configs/vehicles/bluerov2-heavy_step.yaml --seed 3", "a vehicle preset on another noise draw"),
    ],
    "validate": [
        ("mpc-depth validate my_auv.yaml", "check a scenario file and name every problem"),
        ("mpc-depth validate configs/paper/step.yaml --set controller.alpha=0.05", "check it with an override"),
    ],
    "solvers": [("mpc-depth solvers", "the QP back-ends, and which are installed")],
    "compare-solvers": [
        ("mpc-depth compare-solvers configs/paper/step.yaml --tol 1e-6", "every exact back-end against DAQP"),
        (
            "mpc-depth compare-solvers configs/examples/electrical.yaml --variant electrical --conic-tol 1e-5",
            "the electrical cost's power-cone back-ends",
        ),
    ],
    "plot": [
        ("mpc-depth plot runs/step", "trajectory.png of a run folder"),
        ("mpc-depth plot runs/sweep-1 runs/sweep-2", "the figures of two sweep folders"),
    ],
    "sweep": [
        ("mpc-depth sweep configs/sweeps/alpha_beta.yaml --out runs/ab", "the shipped α × β sweep file"),
        (
            "mpc-depth sweep configs/paper/sine.yaml --grid controller.beta=log:-5:-2:7 --seeds 3 --variant energy",
            "β on a log grid over 3 noise seeds, filling rows from the variant energy",
        ),
        ("mpc-depth sweep configs/sweeps/alpha_beta.yaml --out runs/ab --resume", "complete an interrupted sweep"),
    ],
    "stability": [
        ("mpc-depth stability", "the spectral-radius map of the paper's step model"),
        (
            "mpc-depth stability configs/vehicles/dsrv_step.yaml --alpha log:-3:1:30 --beta log:-4:0:30",
            "a vehicle's map on your own axes",
        ),
    ],
    "reproduce": [
        ("mpc-depth reproduce --seeds 10", "the paper's Tables 3-5 over 10 noise seeds, judged against the paper"),
        ("mpc-depth reproduce --seeds 2 --plot --out runs/paper", "a quick pass with the paper's figures"),
    ],
    "tune": [
        ("mpc-depth tune configs/paper/sine.yaml --max-error 0.05", "the largest β whose mean error stays <= 5 cm"),
        (
            "mpc-depth tune configs/paper/step.yaml -e 0.06 --alpha --energy-metric energy_j",
            "α and β together, least joules",
        ),
    ],
    "init": [("mpc-depth init configs", "copy the shipped configs to start your own")],
    "frontier": [
        ("mpc-depth frontier configs/paper/step.yaml --seeds 3", "least joules for each error level, every family"),
        (
            "mpc-depth frontier configs/paper/step.yaml --seeds 1 --points 3 --families alpha,beta --no-plot",
            "a quick look at two families",
        ),
    ],
    "vehicles": [
        ("mpc-depth vehicles", "the shipped vehicle presets"),
        ("mpc-depth vehicles bluerov2-heavy --json", "one preset's data and sources as JSON"),
        ("mpc-depth vehicles t200-16v", "a thruster preset: limits, power at 10 N, the power law that fits it"),
    ],
    "export": [
        (
            "mpc-depth export configs/paper/step.yaml --out c/step --check",
            "the step's controller as C, checked in the loop",
        ),
        (
            "mpc-depth export configs/paper/step.yaml --set controller.solver=daqp --out c/step-qp --check",
            "the exact box QP, with its iteration bound",
        ),
        (
            "mpc-depth export configs/vehicles/bluerov2-heavy_step.yaml --precision float --prefix rov --out c/rov",
            "a vehicle preset in single precision",
        ),
    ],
}


def epilog(command: str) -> str:
    """The --help Examples block of `command` (rich markup; one paragraph per example)."""
    lines = ["[bold]Examples[/]"]
    for line, what in EXAMPLES[command]:
        lines.append(f"[dim]# {what}[/]\n{line}")
    return "\n\n".join(lines)
