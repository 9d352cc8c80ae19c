"""The help texts of ``flutter-track``: program description, command summaries and epilogs."""

PROG = "flutter-track"
MODEL_HELP = "built-in model name (see 'flutter-track models') or path/to/file.py:function"
SET_HELP = "parameter override NAME=VALUE (repeatable); NAME_deg=VALUE gives an angle in degrees"
START_HELP = "start guess of the state, refined by Newton (repeatable: one run per start)"
STATE_HELP = "the equilibrium state (default: the origin)"

DESCRIPTION = """\
Continuation and bifurcation analysis of whirl flutter models (and any autonomous ODE) on CasADi.

Models are built-in names or a user's path/to/file.py:function returning flutter_casadi.Model.
Commands print their results; -o DIR also writes DIR/summary.json, arrays (NPZ) and plots (PNG).
Bad input is a one-line error with exit code 2. Ctrl-C or SIGTERM stops the run and writes what was
computed (exit code 130 or 143; a second signal exits at once).
"""

CONTINUE_EPILOG = """\
The equilibrium at the start value of P (its --set value or datum) is found by Newton from --start
(default: the origin) and followed both ways to the ends of the range. LP, BP and HB points are
located by their defining systems; at each BP the crossing branch is followed too. Printed: one
row per special point (BR branch, PT point index, TY type: EP end, LP fold, BP branch point, HB
Hopf, UZ user mark), the parameter, state values (--show) and omega at HB.

examples:
  flutter-track continue basic --set K_psi=0.3 --param K_theta --range 0 0.5 --start 0,0,0,0 -o out
  flutter-track continue basic-freeplay --set K_psi=0.3 --set K_theta=0.4 --param K_theta \\
      --range 0.05 0.5 --start 0.002,0.0004,0,0
  flutter-track continue my_model.py:fold --param mu --range -1 2 --start 1
"""


STUDY_EPILOG = """\
Each job is one grid point: the problem file's parameters with the point's values set, every
continuation and curve analysis run in order (other analyses are not part of a study). --over names
a parameter no analysis continues (NAME_deg in degrees); values V1,V2,... or LO:HI:N (N even steps).

Written into DIR (default results/NAME-study/): jobs/KEY/ per job (summary.json and branch NPZ, as
'run' writes them; KEY is a hash of the job), study.json (every job, its values and status, updated
as jobs finish) and summary.json (every branch of every job, numbered across the study, each with
its job's values; plus "jobs": values, status and reason of each). Rerunning the command (after
Ctrl-C, a crash or with more values) runs only the jobs without a result on disk. A job that fails
is recorded with its reason and the others go on (exit code 0, a warning line).

Executors: a local process pool (default; --workers N, default the CPU count), a Dask cluster at
--scheduler tcp://HOST:PORT (workers need flutter-casadi installed and, for a user's model, its
file at the same path), --executor dask for a local Dask cluster of N workers, or serial.

examples:
  flutter-track study problems/fig09.toml --over K_psi=0.2,0.3,0.4 --workers 2
  flutter-track study problems/fig10.toml --over delta_deg=0.05,0.1 --over K_psi=0.25:0.35:3
  flutter-track study problems/fig09.toml --over K_psi=0.2,0.3 --scheduler tcp://10.0.0.5:8786
"""

COMMANDS = {  # name: (one-line help, description, epilog)
    "models": (
        "list the models, their parameters and datum values",
        "List the built-in models (or the named ones) with their states, parameters, datum values and units.",
        "examples:\n  flutter-track models\n  flutter-track models basic-freeplay my_model.py:build",
    ),
    "linear": (
        "eigenvalues, frequency and damping of each mode at an equilibrium",
        "Linear analysis at an equilibrium (default: the origin): eigenvalues of the exact Jacobian,\n"
        "frequency |lambda| (rad/s), damping ratio -Re(lambda)/|lambda| and the dominant degree of\n"
        "freedom of each mode.",
        "example:\n  flutter-track linear basic --set K_theta=0.2 --set K_psi=0.3",
    ),
    "map": (
        "stability map and boundary curves in two parameters",
        "Classify a grid in two parameters (stable, oscillatory, divergence) by the eigenvalues at an\n"
        "equilibrium, and locate the Hopf and divergence boundary curves along every grid line.",
        "example:\n  flutter-track map basic --x K_theta 0 1 --y K_psi 0 1 --n 61 61 -o out",
    ),
    "continue": (
        "one-parameter continuation of equilibria, special points located",
        "One-parameter continuation (AUTO-style): equilibria, their stability and special points.",
        CONTINUE_EPILOG,
    ),
    "run": (
        "run a study from a problem file (TOML)",
        "Run every analysis of a problem file and write summary.json, arrays, the figure (NAME.png)\n"
        "and summary.md into DIR (default results/NAME/, NAME = the file's stem).",
        None,  # the problem-file schema, filled in by build_parser
    ),
    "plot": (
        "draw a problem file's figure and summary again from its results, nothing recomputed",
        "Read the results directory DIR that 'run' wrote (default results/NAME/), draw the panels of\n"
        "the problem file as it is now into DIR/NAME.png and write DIR/summary.md again: a panel's\n"
        "limits, titles or layout changed without running the analyses again. Panels of simulations,\n"
        "sweeps and orbit profiles are redrawn by 'run' only.",
        "example (after a run: a panel changed, the figure drawn again in a second):\n"
        "  flutter-track run problems/fig04.toml -o out && flutter-track plot problems/fig04.toml -o out",
    ),
    "study": (
        "a problem file's continuations over a grid of parameter values (a parameter study)",
        "Run the continuation and curve analyses of a problem file once for every combination of the\n"
        "--over values (a grid), as independent jobs on a local process pool, on Dask, or serially.",
        STUDY_EPILOG,
    ),
    "codegen": (
        "the model's right-hand side and Jacobians as a C library (source, header, Makefile, example)",
        "Write C for f(y, p), f_y and f_p of MODEL into DIR with a header documenting every input and\n"
        "output (state and parameter order, datum values, units), a Makefile whose default target\n"
        "builds lib<name>.so and an example program, and a README on calling it from C and Python.",
        "Example:\n  flutter-track codegen basic-freeplay -o lib && make -C lib && lib/example",
    ),
}
