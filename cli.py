"""The ``tribodyn`` command line: a thin, declarative typer app over the library.

Each command parses its options (declared once, below, as ``Annotated`` aliases whose help comes from the variables
table :mod:`tehl_solver.variables`), calls one library function and writes the result with :func:`emit` (JSON, or
the text of :mod:`studies.cli_text`). :func:`command` registers a command inside :func:`cli_errors`: library errors
(``ValueError`` for bad input, :class:`tehl_solver.ConvergenceError` and friends for numerical failure, ``OSError``)
become one ``Error: ...`` line on stderr and exit code 2, and so do click's own parse errors (a word for a number,
a missing value, an unknown option; :class:`OneLineErrors`). Library warnings are shown once each after the
command, as ``Warning: ...`` lines on stderr. The library itself never prints or exits. Libraries are imported
inside the commands, so that ``tribodyn --help`` loads neither torch nor numba.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import json
import os
import sys
import tempfile
import time
import traceback
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from studies import cli_text as text

try:  # typer 0.2x vendors click as typer._click; earlier versions use click itself
    from typer._click.exceptions import NoArgsIsHelpError, UsageError
except ImportError:  # pragma: no cover
    from click.exceptions import NoArgsIsHelpError, UsageError

EXIT_USAGE = 2
EXIT_BUG = 1


class OneLineErrors(TyperGroup):
    """The app's group: click's parse errors (``UsageError``) print one ``Error:`` line and exit 2, no usage block.

    Parsing of the group and of every command below it runs inside :meth:`make_context` or :meth:`invoke` of the
    top-level group, so catching here covers all commands; a bare ``tribodyn`` still prints the help.
    """

    def make_context(self, *args, **kwargs):
        with _one_line():
            return super().make_context(*args, **kwargs)

    def invoke(self, ctx):
        with _one_line():
            return super().invoke(ctx)


@contextlib.contextmanager
def _one_line():
    try:
        yield
    except NoArgsIsHelpError:
        raise
    except UsageError as exc:
        exc.ctx = None  # without a context UsageError.show prints only "Error: <message>"
        raise


app = typer.Typer(
    name="tribodyn", cls=OneLineErrors, no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
    help="Tribo-dynamics of planetary gears: TEHL oracle, design of experiments, surrogates, dynamics.",
    rich_markup_mode=None,  # unit brackets such as [m] in help texts are text, not markup
)
gearbox_app = typer.Typer(help="Show or check a gearbox description (TOML).", no_args_is_help=True)
dataset_app = typer.Typer(help="Inspect datasets written by `tribodyn sample`.", no_args_is_help=True)
app.add_typer(gearbox_app, name="gearbox")
app.add_typer(dataset_app, name="dataset")


def _package_version() -> str:
    try:
        return version("tribodyn")
    except PackageNotFoundError:  # running from a source tree that was not installed
        return "0+unknown"


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"tribodyn {_package_version()}")
        raise typer.Exit()


@app.callback()
def main(version_: Annotated[bool, typer.Option("--version", callback=_version_callback, is_eager=True,
                                                help="Show the version and exit.")] = False,
         quiet: Annotated[bool, typer.Option("--quiet", help="No progress bars or step lines on stderr (for "
                                                             "scripts).")] = False) -> None:
    """Tribo-dynamics of planetary gears."""
    from doe.progress import set_quiet

    set_quiet(quiet)


class _Lazy:
    """A module imported on first use, so that ``tribodyn --help`` loads neither torch nor numba."""
    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self._name), attr)


v = _Lazy("studies.validation")  # the checks of the options, messages naming the option
tv = _Lazy("tehl_solver.validation")
dyn = _Lazy("dynamics.gearbox")


# ------------------------------------------------------------------------------------------------ the options
def _variables_table():
    """:mod:`tehl_solver.variables`, read without importing the solver package (numba, scipy) for a fast --help."""
    folder = importlib.util.find_spec("tehl_solver").submodule_search_locations[0]
    spec = importlib.util.spec_from_file_location("_tribodyn_cli_variables", Path(folder) / "variables.py")
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


_VARIABLES = _variables_table()


def _var(name: str) -> str:
    v = _VARIABLES.variable(name)
    return f"{v.description[0].upper()}{v.description[1:]} [{v.unit}]."


def _opt(flag: str, help: str, **kw):
    return typer.Option(flag, help=help, **kw)


R = Annotated[float, _opt("--R", _var("R"))]
Srr = Annotated[float, _opt("--srr", _var("srr"))]
Ue = Annotated[float, _opt("--u-e", _var("u_e"))]
W = Annotated[float, _opt("--w", _var("w"))]
Pair = Annotated[str, _opt("--pair", "sun-planet, planet-planet or planet-ring.")]
Speed = Annotated[float, _opt("--speed-rpm", "Input (sun) speed [rpm].")]
Torque = Annotated[float, _opt("--torque-nm", "Input (sun) torque [N m].")]
Json = Annotated[bool, _opt("--json", "Print one JSON object (SI units) instead of text.")]
GearboxFile = Annotated[Path | None, _opt("--gearbox", "Gearbox TOML file; the embedded default when omitted.")]
Duration = Annotated[float, _opt("--duration", "Recorded (steady-state) window of each dynamic run [s].")]
Workers = Annotated[int | None, _opt("--workers", "Local worker processes (default: all cores; 1: serial).")]
Scheduler = Annotated[str | None, _opt("--scheduler", "Dask scheduler address (instead of local workers).")]
Plot = Annotated[Path | None, _opt("--plot", "Plot file to write (.png, .pdf or .svg).")]
Views = Annotated[Path | None, _opt("--out", "Folder for the table (md, csv) and plot (PNG).")]
Models = Annotated[Path | None, _opt("--models", "Table 1 folder (its best surrogates) or registry file (with "
                                                 "--model-id).")]
ModelIds = Annotated[list[str] | None, _opt("--model-id", "Registry id (or PAIR=ID) of a model to use; repeat once "
                                                          "per pair.")]
Registry = Annotated[Path, _opt("--registry", "Parquet model registry (created when missing).")]
Data = Annotated[Path, _opt("--data", "Dataset (Parquet, from `tribodyn sample`).")]
NTrain = Annotated[int, _opt("--n-train", "Training design points per pair.")]
NTest = Annotated[int, _opt("--n-test", "Independent test design points per pair.")]
Cases = Annotated[Path | None, _opt("--cases", "Study cases TOML; default: the seed's pattern spread over the "
                                               "gearbox's [operating] ranges.")]
OutOfBox = Annotated[str, _opt("--out-of-box", "Queries outside a surrogate's training box: warn (report the "
                                               "fractions), raise (refuse the run) or clip (report only).")]
AllowForeign = Annotated[bool, _opt("--allow-foreign-models", "Use surrogates trained for another gearbox, pair, "
                                    "oil, inlet temperature or solver setting (recorded in the result).")]
Adaptive = Annotated[bool, _opt("--adaptive", "Adaptive designs: add GP-variance batches until the estimated R2 "
                                "(leave-one-out on the acquired points) reaches --target-r2, or --budget points "
                                "are spent.")]
TargetR2 = Annotated[float, _opt("--target-r2", "Estimated R2 on both outputs to stop at.")]
Budget = Annotated[int, _opt("--budget", "Most oracle points of an adaptive design.")]
Lubrication = Annotated[str, _opt("--lubrication", "Contact law: dry, tehl (the surrogates of --models) or, for "
                                                   "a sweep, both.")]
SpeedMin = Annotated[float | None, _opt("--speed-min", "Lowest sun speed [rpm].")]
SpeedMax = Annotated[float | None, _opt("--speed-max", "Highest sun speed [rpm].")]
NSpeeds = Annotated[int, _opt("--n-speeds", "Grid speeds.")]
Out = functools.partial(_opt, "--out")


# ------------------------------------------------------------------------------------- errors, outputs, emit
def fail(message: str, code: int = EXIT_USAGE) -> typer.Exit:
    """Print one ``Error:`` line on stderr and return the exit to raise."""
    typer.echo(f"Error: {message}", err=True)
    return typer.Exit(code)


#: Numerical failures of a valid run, not bugs: (module, class name; subclasses count too), looked up among the
#: modules already imported (the commands import their libraries lazily).
_NUMERICAL_FAILURES = (("tehl_solver.errors", "ConvergenceError"), ("dynamics.integrate", "InstabilityError"),
                       ("doe.runner", "WorkerPoolError"))


def _numerical_failures() -> tuple[type, ...]:
    found = (getattr(sys.modules.get(module), name, None) for module, name in _NUMERICAL_FAILURES)
    return tuple(cls for cls in found if isinstance(cls, type))


def _log_bug(exc: BaseException) -> Path | None:
    """Write the traceback of an unexpected error to a log file; its path (None if even that fails)."""
    folder = Path(os.environ.get("TRIBODYN_LOG_DIR") or tempfile.gettempdir())
    try:
        fd, name = tempfile.mkstemp(prefix=f"tribodyn-bug-{time.strftime('%Y%m%d-%H%M%S')}-", suffix=".log",
                                    dir=folder)
        with os.fdopen(fd, "w") as handle:
            handle.write(f"tribodyn {_package_version()}, python {sys.version.split()[0]}\n")
            handle.write(f"command line: {' '.join(sys.argv)}\n\n{''.join(traceback.format_exception(exc))}")
    except OSError:
        return None
    return Path(name)


def _error_exit(exc: Exception) -> typer.Exit:
    """The one ``Error:`` line of an exception: user errors exit 2, anything unexpected is a bug (exit 1)."""
    if isinstance(exc, KeyboardInterrupt):
        return fail(str(exc) or "interrupted", code=130)
    if isinstance(exc, OSError):
        return fail(text.os_error_text(exc))
    if isinstance(exc, (ValueError, *_numerical_failures())):
        return fail(str(exc))
    log = _log_bug(exc)
    where = f"; the traceback is in {log}" if log else ""
    return fail(f"internal error (a bug in tribodyn, please report it): {type(exc).__name__}: {exc}{where}",
                code=EXIT_BUG)


def _show_warnings(caught: list, failed: bool) -> None:
    """Each distinct warning once, as a ``Warning:`` line on stderr; none after a failure, whose ``Error:`` line is
    all it prints (the warnings were about a result that is not written)."""
    if failed:
        return
    lines = (str(w.message) if w.category is UserWarning else f"{w.category.__name__}: {w.message}" for w in caught)
    for line in dict.fromkeys(lines):
        typer.echo(f"Warning: {line}", err=True)


def cli_errors(func):
    """Run a command inside the error handling: one ``Error:`` line per failure, warnings shown after it.

    User errors are ``ValueError`` (the library's bad-input type, :class:`tehl_solver.validation.InputError`
    among them), the numerical failures of :data:`_NUMERICAL_FAILURES` and ``OSError`` (the line names the file
    and the system's reason); they exit 2. Anything else (``KeyError``, ``TypeError``, ...) is a bug: one line says
    so and names a log file with the full traceback, exit 1. Ctrl-C exits 130. A failed command removes the new
    output files it had checked (:class:`studies.validation.NewOutputs`).
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        failed, caught = True, []
        outputs().paths.clear()
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("default")  # once per location: a warning in a loop is recorded once
                try:
                    result = func(*args, **kwargs)
                    failed = False
                    return result
                except typer.Exit as exc:
                    failed = exc.exit_code != 0
                    raise
                except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - sorted in _error_exit
                    raise _error_exit(exc) from None
        finally:
            if failed:
                outputs().remove()
            outputs().paths.clear()
            _show_warnings(list(caught), failed)  # after the recording context: outside the list being read

    return wrapper


def command(name: str, group: typer.Typer = app):
    """Register ``func`` as the command ``name`` of ``group`` inside :func:`cli_errors`."""
    return lambda func: group.command(name)(cli_errors(func))


def emit(payload, as_json: bool, render) -> None:
    """Print ``payload`` as one JSON object (numpy scalars and arrays converted), or ``render(payload)`` as text."""
    if as_json:
        from tehl_solver.provenance import json_default

        typer.echo(json.dumps(payload, default=json_default, indent=2))
    else:
        typer.echo(render(payload))


@functools.cache
def outputs():
    """The output paths the running command checked (:class:`studies.validation.NewOutputs`), one per process."""
    from studies.validation import NewOutputs

    return NewOutputs()


def _progress(line: str) -> None:
    typer.echo(line, err=True)


# --------------------------------------------------------------------------------- gearbox, kinematics, TEHL
@command("show", gearbox_app)
def gearbox_show(file: Annotated[Path | None, typer.Argument(help="Gearbox TOML file; the embedded default when "
                                                                  "omitted.")] = None, as_json: Json = False) -> None:
    """Print the derived geometry of a gearbox: radii, centre distances, contact ratios, phases, masses."""
    from studies.geometry_summary import format_geometry, geometry_summary

    gearbox = dyn.load_gearbox(file)
    emit(geometry_summary(gearbox) if as_json else gearbox, as_json, format_geometry)


@command("check", gearbox_app)
def gearbox_check(file: Annotated[Path, typer.Argument(help="Gearbox TOML file to validate.")]) -> None:
    """Validate a gearbox file: keys, types, physical values, geometry and assembly."""
    gearbox = dyn.load_gearbox(file)
    typer.echo(f"OK: {file} describes a valid {gearbox.kind} set with {gearbox.n_sets} planet sets")


@command("kinematics")
def kinematics(pair: Pair, speed_rpm: Speed, torque_nm: Torque, gearbox_file: GearboxFile = None,
               n_points: Annotated[int, _opt("--n-points", "Positions along the path of contact.")] = 201,
               as_json: Json = False, plot: Plot = None) -> None:
    """R, u_e, srr and w along the path of contact of one mesh (seed Eqs. 1-4)."""
    from dynamics.kinematics import mesh_kinematics

    v.speed("--speed-rpm", speed_rpm), v.torque("--torque-nm", torque_nm), v.path_points("--n-points", n_points)
    plot = outputs().file("--plot", plot, plot=True)
    kin = mesh_kinematics(dyn.load_gearbox(gearbox_file), pair, speed_rpm, torque_nm, n_points)
    if plot is not None:
        from dynamics.kinematics_plots import plot_mesh_kinematics

        plot_mesh_kinematics(kin, plot)
    emit(kin.as_dict(), as_json, lambda _: text.kinematics_text(kin, pair, speed_rpm, torque_nm, plot))


@command("solve")
def tehl_solve(R: R, u_e: Ue, srr: Srr, w: W, T0: Annotated[float, _opt("--T0", "Inlet temperature [K].")] = 313.15,
               isothermal: Annotated[bool, _opt("--isothermal", "Isothermal solve at T0.")] = False,
               rheology: Annotated[str, _opt("--rheology", "newtonian or eyring.")] = "eyring",
               lubricant: Annotated[str, _opt("--lubricant", "Preset name or TOML file.")] = "iso-vg-32",
               solid: Annotated[str, _opt("--solid", "Preset name or TOML file.")] = "steel",
               json_out: Json = False, plot: Plot = None) -> None:
    """Solve one (thermal) EHL line contact with the TEHL oracle."""
    from tehl_solver import Contact, solve

    plot = outputs().file("--plot", plot, plot=True)
    result = solve(Contact(R=R, u_e=u_e, srr=srr, w=w, T0=T0), lubricant, solid, thermal=not isothermal,
                   rheology=rheology)
    if plot is not None:
        from tehl_solver.plots import plot_solution

        plot_solution(result, plot)
    emit(result.scalars(), json_out, lambda _: text.solve_text(result))


@command("lubrication-map")
def tehl_lubrication_map(out: Annotated[Path, Out("Output folder.")] = Path("out/lubrication-map"),
                         gearbox_file: Annotated[Path | None, _opt("--gearbox", "Map this gearbox's pairs over its "
                                                                   "envelope instead of the seed's section 4.1.")]
                         = None) -> None:
    """The seed's section 4.1 lubrication study beside the paper's numbers, or a gearbox's own map (--gearbox)."""
    from studies.gearbox_map import gearbox_lubrication_map
    from studies.lubrication_map import lubrication_map

    out = outputs().folder("--out", out)
    if gearbox_file is not None:
        own = gearbox_lubrication_map(out, dyn.load_gearbox(gearbox_file))
        typer.echo(f"{own.table_md.read_text()}\nwrote {own.table_md}, {own.table_csv}, {own.plot}")
        return
    result = lubrication_map(out)
    typer.echo(f"{result.table_md.read_text()}\nwrote {result.table_md}, {result.table_csv}, "
               + ", ".join(str(p) for p in result.plots))


# --------------------------------------------------------------------------------- design of experiments
@command("sample")
def sample(pair: Pair, seed: Annotated[int, _opt("--seed", "Seed of the Latin hypercube (>= 0).")],
           out: Annotated[Path, Out("Parquet file to write.")],
           n: Annotated[int | None, _opt("--n", "Number of design points (>= 2); not with --adaptive.")] = None,
           adaptive: Adaptive = False, target_r2: TargetR2 = 0.999,
           target_nrmse: Annotated[float | None, _opt("--target-nrmse", "With --adaptive: also NRMSE <= this on "
                                                                        "both outputs.")] = None,
           budget: Budget = 400, n0: Annotated[int, _opt("--n0", "With --adaptive: points of the starting Latin "
                                                                "hypercube.")] = 40,
           batch: Annotated[int, _opt("--batch", "With --adaptive: points per round.")] = 20,
           gearbox_file: GearboxFile = None, workers: Workers = None, scheduler: Scheduler = None,
           resume: Annotated[bool, _opt("--resume", "Continue an interrupted run from its checkpoint.")] = False,
           as_json: Json = False,
           progress: Annotated[bool | None, _opt("--progress/--no-progress", "Progress bar with ETA on stderr "
                                                 "(default: if a terminal).")] = None) -> None:
    """Latin hypercube (or an adaptive design) over a pair's design space, TEHL oracle, checkpointed -> Parquet."""
    from studies.sampling import sample_design
    from surrogates.adaptive import AdaptiveSettings

    if (n is None) == (not adaptive):
        raise ValueError("give --n (a Latin hypercube) or --adaptive (an adaptive design), one of the two")
    if n is not None:
        v.points("--n", n)
    v.seed("--seed", seed), v.workers("--workers", workers), v.scheduler("--scheduler", scheduler)
    settings = AdaptiveSettings(target_r2=target_r2, target_nrmse=target_nrmse, budget=budget, n0=n0,
                                batch=batch) if adaptive else None
    summary, res = sample_design(pair, outputs().file("--out", out, cleanup=False), seed=seed, n=n, adaptive=settings,
                                 gearbox=gearbox_file, workers=workers, scheduler=scheduler, resume=resume,
                                 progress=sys.stderr.isatty() if progress is None else progress)
    emit(summary, as_json, lambda s: text.sample_text(s, res))


@command("info", dataset_app)
def dataset_info(file: Annotated[Path, typer.Argument(help="Dataset (Parquet) file.")], as_json: Json = False) -> None:
    """Metadata, counts, failed rows and ranges of a dataset (schema and content hash verified)."""
    from doe.dataset import load_dataset
    from doe.info import format_summary

    ds = load_dataset(v.input_file("FILE", file))
    emit(ds.summary() if as_json else ds, as_json, format_summary)


# --------------------------------------------------------------------------------------------- surrogates
@command("fit")
def fit(data: Data, family: Annotated[str, _opt("--family", "Surrogate family: rsm, gp or mlp.")],
        basis: Annotated[str | None, _opt("--basis", "rsm basis: seed23 (Eq. 14), linear, quadratic, cubic, ...")]
        = None, registry: Registry = Path("surrogate-registry.parquet"), as_json: Json = False) -> None:
    """Fit a surrogate family on a dataset and register it; prints the model id."""
    from surrogates.registry import check_registry
    from surrogates.workflow import fit_dataset

    v.input_file("--data", data), v.registry_file("--registry", registry), check_registry(registry)
    report = fit_dataset(data, family, basis=basis, registry=registry)
    emit(report.as_dict(), as_json, lambda _: text.fit_text(report))


@command("evaluate")
def evaluate_model(model: Annotated[str, _opt("--model", "Model id (or unique prefix) in the registry.")],
                   data: Data, registry: Registry = Path("surrogate-registry.parquet"), as_json: Json = False) -> None:
    """Score a registered model on a dataset (R2, RMSE, NRMSE, MAE, max error per output)."""
    from surrogates.workflow import evaluate_dataset

    v.input_file("--data", data), v.input_file("--registry", registry)
    if not model.strip():
        raise ValueError("--model must name a model id or id prefix, '' was given")
    report = evaluate_dataset(model, data, registry=registry)
    if report.on_training_data:
        warnings.warn("this is the model's training dataset; the scores are in-sample", UserWarning, stacklevel=1)
    emit(report.as_dict(), as_json, lambda _: text.evaluate_text(report))


@command("compare")
def compare(train: Annotated[Path, _opt("--train", "Training dataset.")],
            test: Annotated[Path, _opt("--test", "Independent test dataset.")],
            families: Annotated[str, _opt("--families", "Comma-separated families: rsm, gp, mlp, rsm:<basis>[+log].")]
            = "rsm,gp,mlp", as_json: Json = False) -> None:
    """Fit every family on one dataset, score on another: one table of family x output x metrics x times."""
    from surrogates.compare import compare_datasets

    v.input_file("--train", train), v.input_file("--test", test)
    specs = [f.strip() for f in families.split(",") if f.strip()]
    if not specs:
        raise ValueError("--families must name at least one family")
    result = compare_datasets(train, test, specs)
    emit({"train": str(train), "test": str(test), "rows": result.table.to_dict(orient="records"),
          "skipped": result.skipped}, as_json, lambda _: text.compare_text(result))


@command("table1")
def table1(out: Annotated[Path, Out("Output folder (datasets there are reused).")] = Path("out/table1"),
           n_train: NTrain = 250, n_test: NTest = 100, gearbox_file: GearboxFile = None, workers: Workers = None,
           adaptive: Adaptive = False, target_r2: TargetR2 = 0.999, budget: Budget = 400) -> None:
    """Seed's Table 1 beside this run's: every family on held-out designs of each pair; md, csv, json, plots."""
    from studies.table1 import build_table1
    from surrogates.adaptive import AdaptiveSettings

    v.points("--n-train", n_train, 1), v.points("--n-test", n_test, 1), v.workers("--workers", workers)
    settings = AdaptiveSettings(target_r2=target_r2, budget=budget) if adaptive else None
    result = build_table1(outputs().folder("--out", out), n_train=n_train, n_test=n_test, gearbox=gearbox_file,
                          workers=workers, progress=sys.stderr.isatty(), adaptive=settings)
    typer.echo(text.table1_text(result))


# ---------------------------------------------------------------------------------------------- dynamics
@command("simulate")
def simulate_command(speed_rpm: Speed, torque_nm: Torque, lubrication: Lubrication = "dry",
                     models: Models = Path("out/table1"), model_ids: ModelIds = None,
                     gearbox_file: GearboxFile = None, allow_foreign: AllowForeign = False,
                     out_of_box: OutOfBox = "warn", duration: Duration = 0.2,
                     out: Annotated[Path | None, Out("Parquet file for time series and settings.")] = None,
                     plot: Annotated[Path | None, _opt("--plot", "Folder for PNG plots.")] = None,
                     as_json: Json = False) -> None:
    """Dynamic run of the lumped-parameter model: mesh forces, accelerations, dynamic factors."""
    from dynamics.lubrication import OUT_OF_BOX_POLICIES
    from dynamics.simulate import run_simulation
    from studies.surrogate_models import surrogate_lubrication

    v.speed("--speed-rpm", speed_rpm), v.torque("--torque-nm", torque_nm), v.duration("--duration", duration)
    tv.check_choice("--out-of-box", out_of_box, OUT_OF_BOX_POLICIES)
    tv.check_choice("--lubrication", lubrication, ("dry", "tehl"))
    gearbox = dyn.load_gearbox(gearbox_file)
    v.dynamic_window(gearbox, speed_rpm, torque_nm, duration)
    if lubrication == "tehl" and not models.exists():
        raise ValueError(f"--models {str(models)!r} does not exist (a Table 1 folder or a registry file)")
    out, plot = outputs().file("--out", out), outputs().folder("--plot", plot)
    law = surrogate_lubrication(models, model_ids or (), gearbox=gearbox, allow_foreign=allow_foreign,
                                out_of_box=out_of_box) if lubrication == "tehl" else "dry"
    summary = run_simulation(gearbox, speed_rpm, torque_nm, duration=duration, lubrication=law, out=out, plot=plot)
    if getattr(law, "foreign_models", []):
        summary["foreign_models"] = law.foreign_models
        for note in law.foreign_models:
            warnings.warn(f"used although it does not match this run: {note}", UserWarning, stacklevel=1)
    emit(summary, as_json, text.simulate_text)


@command("modes")
def modes_command(gearbox_file: GearboxFile = None,
                  speed_rpm: Annotated[float, _opt("--speed-rpm", "Sun speed for the gyroscopic terms [rpm].")] = 0.0,
                  as_json: Json = False) -> None:
    """Natural frequencies of the lumped-parameter model with their mode types."""
    from dynamics.modes import modes_table

    v.speed("--speed-rpm", speed_rpm, zero=True)
    emit(modes_table(gearbox_file, speed_rpm), as_json, lambda table: text.modes_text(table, speed_rpm))


# ------------------------------------------------------------------------------- the seed's studies, the job
def _job_settings(n_train, n_test, workers, duration, cases, allow_foreign, out_of_box, adaptive, target_r2, budget):
    """The main job's settings from the options that ``study`` and ``run`` share, checked before any stage."""
    from studies.main_job import MainJobSettings

    v.points("--n-train", n_train, 1), v.points("--n-test", n_test, 1), v.workers("--workers", workers)
    v.duration("--duration", duration)
    if cases is not None:
        v.input_file("--cases", cases)
    return MainJobSettings(n_train=n_train, n_test=n_test, workers=workers, study_duration=duration,
                           cases_file=None if cases is None else str(cases), allow_foreign_models=allow_foreign,
                           out_of_box=out_of_box, adaptive=adaptive, target_r2=target_r2, budget=budget)


@command("study")
def study(name: Annotated[str, typer.Argument(help="speed, torque, modification or vibration.")],
          out: Annotated[Path, Out("Output directory (surrogates in it are reused).")] = Path("out"),
          gearbox_file: GearboxFile = None, n_train: NTrain = 250, n_test: NTest = 100, workers: Workers = None,
          cases: Cases = None, allow_foreign: AllowForeign = False, out_of_box: OutOfBox = "warn",
          duration: Duration = 0.05, as_json: Json = False, adaptive: Adaptive = False, target_r2: TargetR2 = 0.999,
          budget: Budget = 400) -> None:
    """One of the seed's tribo-dynamic studies, dry against lubricated (table, plots, findings)."""
    from studies import STUDIES
    from studies.main_job import run_named_study

    tv.check_choice("study", name, STUDIES)
    settings = _job_settings(n_train, n_test, workers, duration, cases, allow_foreign, out_of_box, adaptive,
                             target_r2, budget)
    emit(run_named_study(name, outputs().folder("--out", out), gearbox_file, settings, progress=_progress), as_json,
         text.study_text)


@command("run")
def run(out: Annotated[Path, Out("Output directory; finished stages in it are reused.")] = Path("out"),
        gearbox_file: GearboxFile = None, n_train: NTrain = 250, n_test: NTest = 100, workers: Workers = None,
        cases: Cases = None, allow_foreign: AllowForeign = False, out_of_box: OutOfBox = "warn",
        duration: Duration = 0.05, adaptive: Adaptive = False, target_r2: TargetR2 = 0.999,
        budget: Budget = 400) -> None:
    """The main job: sample, fit, Table 1, lubrication map, modes, coupling check, studies, report.md."""
    from studies.main_job import run_main_job

    settings = _job_settings(n_train, n_test, workers, duration, cases, allow_foreign, out_of_box, adaptive,
                             target_r2, budget)
    result = run_main_job(outputs().folder("--out", out), gearbox_file, settings, progress=_progress)
    typer.echo(f"report: {result.report}")


@command("squeeze-study")
def squeeze_study_command(
        out: Annotated[Path, Out("Folder for the designs and the report.")] = Path("out/squeeze"),
        gearbox_file: GearboxFile = None, n_train: NTrain = 200, n_test: NTest = 80,
        n_squeeze: Annotated[int, _opt("--n-squeeze", "Squeeze-oracle training points per pair.")] = 200,
        damping: Annotated[str, _opt("--damping", "surrogate (a GP of c/k^2) or oracle.")] = "surrogate",
        studies_list: Annotated[str, _opt("--studies", "Seed studies, comma-separated.")] = "speed,torque",
        sweep: Annotated[str, _opt("--sweep", "Speeds of the resonance sweep [rpm], comma-separated.")] = "",
        duration: Duration = 0.05, workers: Workers = 1) -> None:
    """The seed's studies with and without the lubricant's squeeze-film damping (docs/coupling.md)."""
    from studies import STUDIES
    from studies.squeeze_study import run_squeeze_job

    v.points("--n-train", n_train), v.points("--n-test", n_test), v.points("--n-squeeze", n_squeeze, lo=10)
    v.duration("--duration", duration), tv.check_choice("--damping", damping, ("surrogate", "oracle"))
    names, speeds = v.names("--studies", studies_list, STUDIES), v.speeds("--sweep", sweep)
    job = run_squeeze_job(outputs().folder("--out", out), dyn.load_gearbox(gearbox_file), n_train=n_train,
                          n_test=n_test, n_squeeze=n_squeeze, damping=damping, studies=names, duration=duration,
                          sweep_speeds=speeds, workers=v.workers("--workers", workers), progress=_progress)
    typer.echo(text.squeeze_text(job))


# ------------------------------------------------- the engineer's views: film-path, campbell, sweep, sensitivity
@command("film-path")
def film_path_command(pair: Pair, speed_rpm: Speed, torque_nm: Torque, gearbox_file: GearboxFile = None,
                      models: Models = None, model_ids: ModelIds = None,
                      n_points: Annotated[int, _opt("--n-points", "Positions along the path (one oracle solve "
                                                                  "each).")] = 21,
                      out: Views = None, as_json: Json = False) -> None:
    """Film, lambda, pressure, temperature and friction along the path: oracle, surrogate, ISO/TS 6336-22 B."""
    from studies.film_path import film_path_report

    v.speed("--speed-rpm", speed_rpm), v.torque("--torque-nm", torque_nm), v.path_points("--n-points", n_points)
    report = film_path_report(dyn.load_gearbox(gearbox_file), pair, speed_rpm, torque_nm, models=models,
                              model_ids=model_ids or (), n_points=n_points, out_dir=out)
    emit(report, as_json, lambda r: text.film_path_text(r, pair, speed_rpm, torque_nm))


@command("campbell")
def campbell_command(gearbox_file: GearboxFile = None, speed_min: SpeedMin = 100.0,
                     speed_max: Annotated[float | None, _opt("--speed-max", "Highest sun speed [rpm]; default 1.1 x "
                                                             "the top of the gearbox's speed range.")] = None,
                     n_speeds: NSpeeds = 45, orders: Annotated[str, _opt("--orders", "Mesh orders, comma-separated.")]
                     = "1,2,3", out: Views = None, as_json: Json = False) -> None:
    """Natural frequencies against speed with the mesh-order lines and their crossings."""
    from studies.sweeps import campbell_report

    gb = dyn.load_gearbox(gearbox_file)
    top = speed_max if speed_max is not None else 1.1 * gb.operating.speed_range_rpm[1]
    report = campbell_report(gb, v.speed_grid(speed_min, top, n_speeds), v.orders("--orders", orders), out)
    emit(report, as_json, text.campbell_text)


@command("sweep")
def sweep_command(torque_nm: Torque, gearbox_file: GearboxFile = None, speed_min: SpeedMin = None,
                  speed_max: SpeedMax = None, n_speeds: NSpeeds = 36, lubrication: Lubrication = "dry",
                  models: Models = None, model_ids: ModelIds = None, allow_foreign: AllowForeign = False,
                  duration: Duration = 0.05, workers: Workers = 1, scheduler: Scheduler = None, out: Views = None,
                  as_json: Json = False) -> None:
    """Time-domain speed sweep (dry and/or lubricated): dynamic factor, waterfalls, peaks vs Campbell crossings;
    the speeds default to the gearbox's speed range."""
    from studies.surrogate_models import named_lubrications
    from studies.sweeps import sweep_report

    v.torque("--torque-nm", torque_nm), v.duration("--duration", duration), v.workers("--workers", workers)
    v.scheduler("--scheduler", scheduler)
    gb = dyn.load_gearbox(gearbox_file)
    low, high = gb.operating.speed_range_rpm
    laws = named_lubrications(lubrication, models, model_ids or (), gearbox=gb, allow_foreign=allow_foreign)
    report = sweep_report(gb, v.speed_grid(speed_min or low, speed_max or high, n_speeds), torque_nm,
                          lubrications=laws, duration=duration, workers=None if scheduler else workers,
                          scheduler=scheduler, out_dir=out)
    emit(report, as_json, text.sweep_text)


@command("sensitivity")
def sensitivity_command(models: Models = Path("out/table1"), model_ids: ModelIds = None,
                        n_base: Annotated[int, _opt("--n-base", "Sobol' base sample N (a power of 2; N (k + 2) "
                                                                "runs).")] = 1024,
                        out: Views = None, as_json: Json = False) -> None:
    """Sobol' first-order and total indices of h_c and friction over each pair's design space (surrogates)."""
    from studies.sensitivity_report import sensitivity_report

    emit(sensitivity_report(models, model_ids or (), n_base=n_base, out_dir=out), as_json, text.sensitivity_text)


@command("predict")
def predict_command(pair: Pair, r: R, srr: Srr, u_e: Ue, w: W, models: Models = Path("out/table1"),
                    model_ids: ModelIds = None,
                    std: Annotated[bool, _opt("--std", "Also the predictive standard deviation (gp or ensemble "
                                                       "models).")] = False,
                    as_json: Json = False) -> None:
    """A surrogate's h_c and friction at one point, with its standard deviation where it has one."""
    from studies.uncertainty import predict_point

    report = predict_point(models, pair, {"R": r, "srr": srr, "u_e": u_e, "w": w}, model_ids=model_ids or (), std=std)
    emit(report, as_json, lambda rep: text.predict_text(rep, pair))


# ------------------------------------------------------------------------ load sharing under manufacturing errors
@command("load-sharing")
def load_sharing_command(
        torque_nm: Annotated[list[float] | None, _opt("--torque-nm", "Sun torque [N m]; repeat for a sweep (default: "
                                                                     "the gearbox's nominal torque).")] = None,
        gearbox_file: GearboxFile = None,
        errors_file: Annotated[Path | None, _opt("--errors", "TOML file with an [errors] table (docs/gearbox.md); "
                                                             "the options below update it.")] = None,
        pin_tangential: Annotated[str | None, _opt("--pin-tangential", "Tangential pin position errors, one per set, "
                                                                       "comma-separated [m].")] = None,
        pin_radial: Annotated[str | None, _opt("--pin-radial", "Radial pin position errors, one per set, "
                                                               "comma-separated [m].")] = None,
        sun_eccentricity: Annotated[float | None, _opt("--sun-eccentricity", "Sun run-out [m].")] = None,
        sun_stiffness: Annotated[float | None, _opt("--floating-sun-stiffness", "Sun bearing stiffness of the "
                                                    "floating-sun comparison [N/m].")] = None,
        dynamic: Annotated[bool, _opt("--dynamic", "Also a time-domain run at every torque.")] = False,
        speed_rpm: Annotated[float | None, _opt("--speed-rpm", "Sun speed of --dynamic [rpm].")] = None,
        plot: Annotated[Path | None, _opt("--plot", "PNG file: K_gamma against torque.")] = None,
        as_json: Json = False) -> None:
    """Planet load sharing and K_gamma under manufacturing errors, held and floating sun (quasi-static)."""
    from studies.load_sharing import load_sharing_study

    errors = {k: val for k, val in (("pin_tangential", v.numbers("--pin-tangential", pin_tangential)),
                                    ("pin_radial", v.numbers("--pin-radial", pin_radial)),
                                    ("sun_eccentricity", sun_eccentricity)) if val is not None}
    report = load_sharing_study(gearbox_file, torque_nm or None, errors, errors_file=errors_file,
                                sun_stiffness=sun_stiffness, dynamic=dynamic, speed_rpm=speed_rpm, plot=plot)
    emit(report, as_json, text.load_sharing_text)


# ------------------------------------------------------- periodic steady states: frequency response, jumps
@command("response")
def response_command(torque_nm: Torque, speed_from: Annotated[float, _opt("--from", "Lowest sun speed [rpm].")],
                     speed_to: Annotated[float, _opt("--to", "Highest sun speed [rpm].")],
                     gearbox_file: GearboxFile = None,
                     n_speeds: Annotated[int, _opt("--n-speeds", "Grid speeds of the run-up and run-down.")] = 41,
                     mode: Annotated[str, _opt("--mode", "continuation, sweep (run-up and run-down) or both.")]
                     = "both", lubrication: Lubrication = "dry", models: Models = None, model_ids: ModelIds = None,
                     allow_foreign: AllowForeign = False, out_of_box: OutOfBox = "clip",
                     out: Annotated[Path | None, _opt("--out", "Folder for response.json, .parquet and .png.")] = None,
                     as_json: Json = False) -> None:
    """Dynamic factor per mesh against speed from periodic orbits (shooting), with stability and jumps."""
    from dynamics.lubrication import OUT_OF_BOX_POLICIES
    from studies.response import lubricated_response

    v.torque("--torque-nm", torque_nm), v.speed("--from", speed_from), v.speed("--to", speed_to)
    tv.check_choice("--mode", mode, ("continuation", "sweep", "both"))
    tv.check_choice("--lubrication", lubrication, ("dry", "tehl"))
    tv.check_choice("--out-of-box", out_of_box, OUT_OF_BOX_POLICIES)
    if lubrication == "tehl" and (models is None or not models.exists()):
        raise ValueError(f"--lubrication tehl needs --models, a Table 1 folder or a registry file "
                         f"({'none' if models is None else repr(str(models))} was given)")
    report = lubricated_response(dyn.load_gearbox(gearbox_file), torque_nm, speed_from, speed_to,
                                 lubrication=lubrication, models=models, model_ids=model_ids or (),
                                 allow_foreign=allow_foreign, out_of_box=out_of_box, n_speeds=n_speeds, mode=mode,
                                 out_dir=outputs().folder("--out", out))
    for note in report["settings"]["foreign_models"]:
        warnings.warn(f"used although it does not match this run: {note}", UserWarning, stacklevel=1)
    emit({k: val for k, val in report.items() if k != "rows"} if as_json else report, as_json, text.response_text)


# -------------------------------------------------- efficiency map over the operating ranges (tooth friction)
NTorques = Annotated[int, _opt("--n-torques", "Grid torques over the gearbox's torque range.")]
Cycles = Annotated[int, _opt("--cycles", "Mesh periods recorded per run (after --transient-cycles discarded).")]
TransientCycles = Annotated[int, _opt("--transient-cycles", "Mesh periods discarded before recording.")]


@command("efficiency-map")
def efficiency_map_command(gearbox_file: GearboxFile = None, lubrication: Lubrication = "dry", models: Models = None,
                           model_ids: ModelIds = None, allow_foreign: AllowForeign = False, n_speeds: NSpeeds = 4,
                           n_torques: NTorques = 4, cycles: Cycles = 10, transient_cycles: TransientCycles = 20,
                           workers: Workers = 1, scheduler: Scheduler = None, out: Views = None,
                           as_json: Json = False) -> None:
    """Gearbox efficiency (tooth friction) over the [operating] speed and torque ranges, dry and/or lubricated."""
    from studies.efficiency_map import efficiency_map_report
    from studies.surrogate_models import named_lubrications

    v.workers("--workers", workers), v.scheduler("--scheduler", scheduler)
    v.points("--n-speeds", n_speeds), v.points("--n-torques", n_torques)
    v.points("--cycles", cycles, 1), v.points("--transient-cycles", transient_cycles, 1)
    gb = dyn.load_gearbox(gearbox_file)
    laws = named_lubrications(lubrication, models, model_ids or (), gearbox=gb, allow_foreign=allow_foreign)
    report = efficiency_map_report(gb, laws, n_speed=n_speeds, n_torque=n_torques, cycles=cycles,
                                   transient_cycles=transient_cycles, workers=None if scheduler else workers,
                                   scheduler=scheduler, out_dir=outputs().folder("--out", out), show_progress=True)
    emit(report, as_json, text.efficiency_map_text)


# ------------------------------------------------------- the design level: the gear system (docs/design.md)
design_app = typer.Typer(help="Design of the gear system over a design file (TOML, docs/design.md): sample, fit, "
                                  "optimize.",
                         no_args_is_help=True)
app.add_typer(design_app, name="design")
DesignFile = Annotated[Path, typer.Argument(help="Design file (TOML, docs/design.md).", show_default=False)]
DesignSeed = Annotated[int, _opt("--seed", "Seed of the Latin hypercube (the test design of `design fit` takes "
                                           "seed + 1).")]
DesignResume = Annotated[bool, _opt("--resume", "Continue an interrupted run from its checkpoint.")]
DesignN0 = Annotated[int, _opt("--n0", "With --adaptive: points of the starting Latin hypercube.")]
DesignBatch = Annotated[int, _opt("--batch", "With --adaptive: points per round.")]
DesignFamilies = Annotated[list[str] | None, _opt("--family", "Surrogate family (rsm:<basis>, gp, mlp); repeat; "
                                                              "default rsm:quadratic, gp, mlp.")]
DesignOutputs = Annotated[list[str] | None, _opt("--output", "Column to fit (objective, a constraint, "
                                                             "<response>@<scenario>); repeat; default: the objective, "
                                                             "the constraints and their responses per scenario.")]


@command("sample", design_app)
def design_sample(design: DesignFile, out: Annotated[Path, Out("Design dataset (Parquet) to write.")],
                  n: Annotated[int | None, _opt("--n", "Latin hypercube points (or --adaptive).")] = None,
                  seed: DesignSeed = 0, adaptive: Adaptive = False, target_r2: TargetR2 = 0.99, budget: Budget = 60,
                  n0: DesignN0 = 20, batch: DesignBatch = 8, workers: Workers = None, scheduler: Scheduler = None,
                  resume: DesignResume = False, allow_foreign: AllowForeign = False, as_json: Json = False) -> None:
    """True dynamic runs over a design file's variables (Latin hypercube or adaptive), checkpointed -> Parquet."""
    from studies.design_adaptive import adaptive_design
    from studies.design_study import sample_design
    from surrogates.adaptive import AdaptiveSettings

    if (n is None) == (not adaptive):
        raise ValueError("give --n (a Latin hypercube) or --adaptive (an adaptive design), one of the two")
    v.input_file("DESIGN", design), v.seed("--seed", seed), v.workers("--workers", workers)
    v.scheduler("--scheduler", scheduler)
    path = outputs().file("--out", out, cleanup=False)
    if adaptive:
        settings = AdaptiveSettings(target_r2=target_r2, budget=budget, n0=n0, batch=batch, n_candidates=2048)
        report = adaptive_design(design, path, settings=settings, seed=seed, workers=workers, scheduler=scheduler,
                                 resume=resume, allow_foreign=allow_foreign)
        report.update(_design_summary(path))
    else:
        report = sample_design(design, v.points("--n", n), seed, path, workers=workers, scheduler=scheduler,
                               resume=resume, allow_foreign=allow_foreign)
    emit(report, as_json, text.design_sample_text)


def _design_summary(path: Path) -> dict:
    """The sample report's counts of a design dataset (for the adaptive design)."""
    from doe.design_runs import load_design_dataset

    frame, meta = load_design_dataset(path)
    ok = frame[frame["status"] == "ok"]
    return {"design": meta["design"]["name"], "n_ok": int(len(ok)), "n_failed": int(len(frame) - len(ok)),
            "scenarios": [c.split("@", 1)[1] for c in frame.columns if c.startswith("wall_time@")],
            "median_point_wall_time_s": float(frame["wall_time"].median()), "objective": meta["design"]["objective"],
            "objective_range": [float(ok["objective"].min()), float(ok["objective"].max())] if len(ok) else None}


@command("fit", design_app)
def design_fit_command(design: DesignFile,
                       data: Annotated[Path | None, _opt("--data", "Training design dataset (`design sample`); "
                                                                   "with --test.")] = None,
                       test: Annotated[Path | None, _opt("--test", "Independent test design dataset (another "
                                                                   "seed).")] = None,
                       out: Annotated[Path | None, Out("Folder: sampled designs (without --data), fit.json, the "
                                                       "registry.")] = None,
                       n_train: NTrain = 40, n_test: NTest = 20, seed: DesignSeed = 0,
                       families: DesignFamilies = None, fit_outputs: DesignOutputs = None,
                       registry: Annotated[Path | None, _opt("--registry", "Parquet model registry (default: "
                                                                           "OUT/design-registry.parquet).")] = None,
                       n_base: Annotated[int, _opt("--n-base", "Sobol' base sample (a power of 2).")] = 1024,
                       workers: Workers = None, scheduler: Scheduler = None, as_json: Json = False) -> None:
    """System surrogates of a design's responses: hold-out R2 / RMSE per response, registry, Sobol' indices."""
    from studies.design_study import DEFAULT_DESIGN_FAMILIES, design_fit
    from surrogates.registry import check_registry

    v.input_file("DESIGN", design), v.seed("--seed", seed), v.workers("--workers", workers)
    v.scheduler("--scheduler", scheduler), v.points("--n-train", n_train), v.points("--n-test", n_test)
    for option, path in (("--data", data), ("--test", test)):
        if path is not None:
            v.input_file(option, path)
    if registry is not None:
        v.registry_file("--registry", registry), check_registry(registry)
    report = design_fit(design, data=data, test=test, out=outputs().folder("--out", out), n_train=n_train,
                        n_test=n_test, seed=seed, workers=workers, scheduler=scheduler,
                        families=tuple(families or DEFAULT_DESIGN_FAMILIES), outputs=fit_outputs, registry=registry,
                        n_base=n_base)
    emit(report, as_json, text.design_fit_text)


# ---------------------------------------------------- the design level: optimiser on the system surrogates
OptBudget = Annotated[int, _opt("--budget", "Most true design points (each: one dynamic run per scenario), the "
                                            "baseline, the initial design and the verification included.")]
OptInitial = Annotated[int, _opt("--n-initial", "Points of the initial design (Latin hypercube; the baseline and "
                                                "--data rows count towards it).")]
OptBatch = Annotated[int, _opt("--batch", "Design points per iteration (run together on --workers).")]


@command("optimize", design_app)
def design_optimize_command(design: DesignFile,
                            out: Annotated[Path, Out("Folder: optimize.md/.html/.json, history, runs, plots.")]
                            = Path("out/design-optimize"),
                            budget: OptBudget = 45, n_initial: OptInitial = 12, batch: OptBatch = 3,
                            seed: DesignSeed = 0,
                            data: Annotated[Path | None, _opt("--data", "Design dataset of this design (`design "
                                                                        "sample`) whose rows start the search.")]
                            = None,
                            workers: Workers = 1, scheduler: Scheduler = None, allow_foreign: AllowForeign = False,
                            as_json: Json = False) -> None:
    """Minimise a design file's objective under its constraints on GP surrogates; the optimum verified by a true run."""
    from studies.design_optimize import optimize_design

    v.input_file("DESIGN", design), v.seed("--seed", seed), v.workers("--workers", workers)
    v.scheduler("--scheduler", scheduler), v.points("--budget", budget, lo=3), v.points("--n-initial", n_initial)
    v.points("--batch", batch, lo=1)
    if data is not None:
        v.input_file("--data", data)
    report = optimize_design(design, outputs().folder("--out", out), budget=budget, n_initial=n_initial,
                             batch_size=batch, seed=seed, data=data, workers=workers, scheduler=scheduler,
                             allow_foreign=allow_foreign)
    emit(report, as_json, text.design_optimize_text)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
