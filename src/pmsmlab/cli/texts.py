"""The words of ``pmsmlab --help``: what pmsmlab is, and per command a description and
examples (plain text, shown as written)."""

from __future__ import annotations

#: ``pmsmlab --help``, above the list of commands.
DESCRIPTION = """\
pmsmlab: field-oriented control of permanent-magnet synchronous motor (PMSM) drives.
Design, simulate and compare a cascade of IMC-designed PI loops against a cascade-free
multivariable MPC on a two-level inverter with SVM that really switches; measure dynamic
stiffness and closed-loop speed Bode diagrams as a test bench would and predict them by
linear analysis; reproduce the paper (Negri et al., 2018) with every claim checked."""

#: ``pmsmlab --help``, below the list of commands.
EPILOG = """\
first steps:
  pmsmlab simulate --controller pi-1     one run of the paper's tracking scenario,
                                         written to runs/simulate (CSV, JSON, PNG)
  pmsmlab compare                        PI-1, PI-2 and MPC-1 side by side
  pmsmlab reproduce --quick              the paper's experiments, coarse (about a minute)
  pmsmlab COMMAND --help                 a command's options, with examples

Results of your runs go to runs/COMMAND (--out DIR picks another folder); the
reproduction writes out/. Exit status: 0 ok, 2 bad input (one line on stderr), 3 a run
diverged or sweep points failed, 130 interrupted, 1 a bug in pmsmlab.
Documentation: README.md and docs/ (errors.md lists every message)."""

#: Per command: (one line for the list of commands, description, examples).
COMMANDS: dict[str, tuple[str, str, str]] = {
    "simulate": (
        "run a scenario with one controller",
        "Run one scenario (a speed reference and a load profile) with one controller on the\n"
        "switched inverter and write simulation.csv (speed, i_d, i_q, v_d, v_q, load torque\n"
        "per control period), simulation.json (every parameter, to repeat the run),\n"
        "simulation_phase_currents.csv (switched) and simulation.png.\n"
        "Without --controller the paper's PI-1 cascade runs (and a line says so).",
        "  pmsmlab simulate --controller mpc-1\n"
        "  pmsmlab simulate --controller pi-1 --scenario large-step --dead-time 5e-6\n"
        "  pmsmlab simulate --controller my_ctrl.py:make --out runs/mine\n"
        "  pmsmlab simulate --from-result runs/simulate/simulation.json --out runs/again",
    ),
    "compare": (
        "run several controllers on one scenario and tabulate figures of merit",
        "Run each controller on the same scenario, overlay them in compare.png and print a\n"
        "table of figures of merit (rise time, overshoot, dip and recovery at each load step,\n"
        "peaks, RMS i_d error), also written to metrics.csv. With --cost cortex-m4f, also\n"
        "what each controller's exported C costs on a Cortex-M4F (cycles per step, flash,\n"
        "RAM; cost.csv).",
        "  pmsmlab compare\n"
        "  pmsmlab compare --controllers pi-1,mpc-1,mpc-1c --scenario large-step\n"
        "  pmsmlab compare --controllers pi-1,mpc-1 --cost cortex-m4f\n"
        "  pmsmlab compare --plant-motor drifted.toml --out runs/drifted",
    ),
    "tune": (
        "IMC design of the PI loops (the paper's Table II)",
        "Print the gains of the current and speed PI loops designed by internal model control\n"
        "from the motor's parameters (the paper's Table II for its motor). An interior motor\n"
        "(L_d, L_q) gets one current PI per axis.",
        "  pmsmlab tune\n  pmsmlab tune --motor ipm.toml --json\n  pmsmlab tune --w-z-factor 1000",
    ),
    "stiffness": (
        "dynamic stiffness sweep: sinusoidal load torque (Figs. 6-8)",
        "Hold an operating point, add a sinusoidal load torque at each frequency and measure\n"
        "the dynamic stiffness T_L/w_m (dB) from the steady-state response, as a bench does;\n"
        "the linear prediction is written beside it (stiffness.csv, .png).",
        "  pmsmlab stiffness --controllers pi-1,mpc-1 --points 12\n"
        "  pmsmlab stiffness --mechanics shaft.toml --motor side.toml --out runs/two-mass",
    ),
    "bode": (
        "closed-loop speed Bode sweep: sinusoidal speed reference (Figs. 9-12)",
        "Hold an operating point, add a sinusoidal speed reference at each frequency and\n"
        "measure the closed-loop gain and phase w_m/w_ref, with the linear prediction beside\n"
        "it (bode.csv, .png).",
        "  pmsmlab bode --controllers pi-1,mpc-1,mpc-2 --fmax 100\n"
        "  pmsmlab bode --controllers mpc-1 --save-traces 15",
    ),
    "robustness": (
        "controllers designed from the nominal motor on drawn plants",
        "Draw plants around the design motor (R, L, k_e, J by a Latin hypercube or a grid, and\n"
        "computation delays), run every controller on each: stability, tracking figures,\n"
        "stiffness and Bode bands, check sweeps by simulation, claims (robustness.csv).",
        "  pmsmlab robustness --draws 200\n"
        "  pmsmlab robustness --controllers pi-1,mpc-1 --J 0.5:3 --delay 0,1 --report",
    ),
    "observers": (
        "sensorless: score observers feeding each controller by one protocol",
        "Run each observer (ortega, reduced-order, injection) feeding each controller on one\n"
        "motor: angle and speed errors over speed and load, parameter errors, dead time and\n"
        "noise, convergence from 90 degrees, the lowest stable speed at rated torque, with\n"
        "claims (observers.csv, a figure per observer, --report).",
        "  pmsmlab observers --motor motulator-ipmsm-2kw --observers ortega,injection\n"
        "  pmsmlab observers --motor motulator-ipmsm-2kw --controllers pi-1,mpc-1c --report",
    ),
    "scenarios": (
        "list the scenarios shipped with pmsmlab",
        "List the scenario files shipped with pmsmlab, each usable as --scenario NAME; copy one\n"
        "to write your own (--scenario FILE.toml).",
        "  pmsmlab scenarios",
    ),
    "reproduce": (
        "every experiment of the paper, its figures, the claims table and a report",
        "Run every experiment of the paper (tracking, stiffness and Bode sweeps), draw its\n"
        "figures with the linear prediction overlaid, check each of its claims by an explicit\n"
        "criterion and write DIR/report.html, report.md and claims.csv. Its CSVs are the\n"
        "regression test of pmsmlab.",
        "  pmsmlab reproduce\n  pmsmlab reproduce --quick --out out-quick\n"
        "  pmsmlab reproduce --single-file",
    ),
    "study": (
        "studies beyond the paper (switching frequency)",
        "Studies beyond the paper; each writes its table, figures and (--report) a report.",
        "  pmsmlab study switching-frequency --fsw 500,1000,2000 --report",
    ),
    "motors": (
        "list the motors shipped with pmsmlab (usable as --motor NAME)",
        "List the shipped motor files: kind, current limit, ratings, the largest torque within\n"
        "the current limit, the corner and maximum speeds on the default inverter, and the\n"
        "source each file cites. Any of them is usable as --motor NAME.",
        "  pmsmlab motors\n  pmsmlab simulate --controller pi-1 --motor motulator-ipmsm-2kw",
    ),
    "envelope": (
        "the torque-speed envelope and each controller on a dynamometer across it",
        "The motor's physical envelope within its current limit I_max and the inverter's\n"
        "U_max = k_u V_dc/sqrt(3) (R included: MTPA, FW, MTPV regions, corner and maximum\n"
        "speed), the steady torque each controller delivers with the shaft held by a\n"
        "dynamometer and the speed reference above it, and the speed bandwidth and 2/20 Hz\n"
        "stiffness at half the envelope torque across the plane (linear, a seeded subset\n"
        "checked by simulated sweeps). Writes envelope.csv, envelope_measured.csv,\n"
        "envelope_dynamics.csv, envelope.json and two figures.",
        "  pmsmlab envelope --motor motulator-ipmsm-2kw --k-u 0.9\n"
        "  pmsmlab envelope --motor my_motor.toml --controllers pi-1,mpc-1c --speeds 0,100,200\n"
        "  pmsmlab envelope --motor siemens-1ft7044 --report --out runs/servo",
    ),
    "export": (
        "write a controller as C99 for a microcontroller, and measure its cost",
        "Write a built-in controller (pi-1, pi-2, mpc-1, mpc-2, mpc-1d, mpc-1c) as C99 with no\n"
        "heap and fixed-size arrays: one header with the step function, the design constants\n"
        "from the same design code as the Python controller, and for mpc-1c DAQP's C sources\n"
        "with its workspace. With --target cortex-m4f, cross-compile it and report flash, RAM\n"
        "and the cycles of each step over a simulated tracking run (docs/export.md).",
        "  pmsmlab export --controller mpc-1\n"
        "  pmsmlab export --controller mpc-1c --precision single --target cortex-m4f\n"
        "  pmsmlab simulate --controller mpc-1 --pil",
    ),
    "switching-frequency": (
        "each controller against the switching frequency (= control rate)",
        "Each controller, the paper's gains held and re-designed for the rate, against the\n"
        "switching frequency: bandwidth, 2/20 Hz stiffness, current ripple, loss proxy and\n"
        "the step's computation time against T_s.",
        "  pmsmlab study switching-frequency\n"
        "  pmsmlab study switching-frequency --fsw 1000,4000 --controllers pi-1,mpc-1",
    ),
}


def command_list(names) -> str:
    """The ``commands:`` block of ``pmsmlab --help``: one line per command.

    Parameters
    ----------
    names : iterable of str
        The commands, in the order shown.
    """
    rows = [f"  {n:<12}{COMMANDS[n][0]}" for n in names]
    return "commands:\n" + "\n".join(rows)


def epilog(command: str) -> str:
    """The ``examples:`` block of ``command``'s help.

    Parameters
    ----------
    command : str
        A key of :data:`COMMANDS`.
    """
    return "examples:\n" + COMMANDS[command][2]
