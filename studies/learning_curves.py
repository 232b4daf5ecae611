"""Learning curves: test accuracy of every family against the number of oracle points, per design and pair.

For each design (the Latin hypercube of Table 1, the adaptive design of :mod:`surrogates.adaptive`) the
families are refitted on growing training sets and scored on the pair's independent test design: R2, NRMSE
(RMSE / range of the test outputs) and the maximum absolute error per output (:mod:`surrogates.scoring`).

Training sets of a curve:

- adaptive design: the points acquired up to the end of a round (the rows in acquisition order, sizes from the
  dataset's ``adaptive.history``), i.e. exactly what the sequential design had at that point;
- Latin hypercube: nested prefixes of the Table 1 design. The first n points of a Latin hypercube of N > n
  points are not a Latin hypercube of n (their strata are those of N), but they are a uniform random subset,
  so the curve is that of a random design of n points, a little pessimistic against a fresh n-point LHS; it
  costs no oracle call. ``benchmarks/bench_adaptive.py`` draws a fresh LHS per n (from a solved pool) instead.

Warm starts: the sizes are fitted in increasing order and each GP fit starts its likelihood optimiser from the
hyperparameters of the fit at the previous (smaller, nested) size, one local optimisation without restarts
(:data:`WARM`), as the adaptive design does from round to round. The start uses no point beyond the first n, so a
curve value still says what n points give; the smallest size is fitted cold. The MLP is refitted cold: started
from the previous size's network (``MLP(init_model=...)``) with fewer Adam epochs it saved about 10 % of the curve's
time on Table 1's datasets and lost up to 8e-4 of test R2 at n = 135 (the network of 20 points is a poor start).
``warm=False`` refits every size from the defaults.

Written files: ``learning_curves.csv`` (one row per pair x design x n x family x output) and
``learning_curves_<pair>.png`` (1 - R2, NRMSE and max error / range against n, log scales).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from surrogates.compare import compare_families, parse_family
from tehl_solver.variables import INPUTS, OUTPUTS

__all__ = ["COLD_FAMILIES", "COLUMNS", "WARM", "curve_sizes", "learning_curve", "merge_curve_parts",
           "plot_learning_curves", "table1_curve_part", "table1_curve_parts", "table1_curves", "write_learning_curves"]

WARM = {"gp": {"n_restarts": 0}}
"""Parameters of a warm-started fit per family besides its start (``theta0``, the previous size's ``theta_``): a
GP runs one local optimisation from the previous size's hyperparameters instead of 1 + 3 starts."""

COLUMNS = ("pair", "design", "n", "family", "output", "r2", "rmse", "nrmse", "max_abs_error", "fit_time_s")


def curve_sizes(n_total: int, steps: Sequence[int] | None = None, k: int = 4, n_min: int = 20) -> list[int]:
    """Training sizes of a curve: ``steps`` (e.g. the adaptive rounds' sizes) thinned to at most ``k`` evenly
    spread ones, or ``k`` evenly spaced sizes in [n_min, n_total]; ``n_total`` always last."""
    if steps is None:
        steps = np.linspace(min(n_min, n_total), n_total, k).round().astype(int).tolist()
    steps = sorted({int(s) for s in steps if n_min <= int(s) <= n_total} | {int(n_total)})
    if len(steps) > k:
        pick = np.unique(np.linspace(0, len(steps) - 1, k).round().astype(int))
        steps = [steps[i] for i in pick]
    return steps


def _warm_params(families: Sequence[str], models: Mapping, params: Mapping[str, dict]) -> dict[str, dict]:
    """``params`` with the warm start of each specification of a :data:`WARM` family fitted in ``models``."""
    out = {spec: dict(p) for spec, p in params.items()}
    for spec in families:
        family = parse_family(spec)[0]
        model = models.get(spec)
        if model is None or family not in WARM:
            continue
        out[spec] = {**out.get(spec, {}), **WARM[family], "theta0": model.theta_}
    return out


def learning_curve(pair: str, design: str, X, Y, Xt, Yt, sizes: Sequence[int], families: Sequence[str], *,
                   box=None, params: Mapping[str, dict] | None = None, known: pd.DataFrame | None = None,
                   warm: bool = True) -> pd.DataFrame:
    """Scores of ``families`` fitted on the first n rows of ``(X, Y)`` for each n in ``sizes``, on ``(Xt, Yt)``.

    Parameters
    ----------
    pair, design : str
        Labels of the rows.
    X, Y : array-like
        Training design in acquisition order, physical units.
    Xt, Yt : array-like
        Independent test design.
    sizes : sequence of int
        Training sizes; a family that cannot be fitted on a size is left out there.
    families, box, params :
        As in :func:`surrogates.compare.compare_families`.
    known : DataFrame, optional
        Rows already scored (Table 1's full-size fits, columns of :data:`COLUMNS`), used for the size they have.
    warm : bool
        Start each GP fit from the fit at the previous size (see the module's docstring).
    """
    X, Y = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
    rows, fit_params = [], dict(params or {})
    for n in sorted(sizes):
        if known is not None and (known["n"] == n).any():
            rows.append(known[known["n"] == n])
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # skipped families are logged by compare_families
            try:
                cmp = compare_families(X[:n], Y[:n], Xt, Yt, families, box=box, params=fit_params)
            except ValueError:
                continue  # no family can be fitted on this few points
        if warm:
            fit_params = _warm_params(families, cmp.models, dict(params or {}))
        t = cmp.table.assign(pair=pair, design=design, n=int(n))
        rows.append(t[list(COLUMNS)])
    return pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=list(COLUMNS))


def plot_learning_curves(table: pd.DataFrame, path: Path, pair: str, target_r2: float | None = None) -> Path:
    """One figure per pair: rows = outputs, columns = 1 - R2, NRMSE, max error / test range; log scales."""
    import matplotlib  # here, not at the module's import: a process that fits and never plots skips pyplot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sub = table[table["pair"] == pair]
    fig, axes = plt.subplots(len(OUTPUTS), 3, figsize=(13, 3.4 * len(OUTPUTS)), squeeze=False)
    styles = {"lhs": "-", "adaptive": "--"}
    colours = {f: f"C{i}" for i, f in enumerate(dict.fromkeys(sub["family"]))}
    for i, output in enumerate(OUTPUTS):
        rows = sub[sub["output"] == output]
        for (design, family), g in rows.groupby(["design", "family"], sort=False):
            g = g.sort_values("n")
            ls = styles.get(design, ":")
            kw = {"ls": ls, "marker": "o", "ms": 3, "color": colours[family], "label": f"{family}, {design}"}
            axes[i, 0].plot(g["n"], np.clip(1.0 - g["r2"], 1e-7, None), **kw)
            axes[i, 1].plot(g["n"], g["nrmse"], **kw)
            # range of the test outputs = RMSE / NRMSE: the maximum error on the NRMSE's scale
            axes[i, 2].plot(g["n"], g["max_abs_error"] * g["nrmse"] / g["rmse"], **kw)
        for j, label in enumerate(("1 - R2", "NRMSE", "max abs error / range")):
            ax = axes[i, j]
            ax.set_yscale("log")
            ax.set_xlabel("oracle points n")
            ax.set_title(f"{output}: {label}")
            ax.grid(True, which="both", alpha=0.3)
        if target_r2 is not None:
            axes[i, 0].axhline(1.0 - target_r2, color="k", lw=0.8, ls=":")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Learning curves, {pair} (test design scores; solid: Latin hypercube, dashed: adaptive)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_learning_curves(table: pd.DataFrame, out_dir: Path, target_r2: float | None = None) -> dict[str, Path]:
    """``learning_curves.csv`` and one ``learning_curves_<pair>.png`` per pair in ``out_dir``."""
    out_dir = Path(out_dir)
    files = {"learning_curves_csv": out_dir / "learning_curves.csv"}
    table.to_csv(files["learning_curves_csv"], index=False)
    for pair in dict.fromkeys(table["pair"]):
        files[f"learning_curves_{pair}"] = plot_learning_curves(table, out_dir / f"learning_curves_{pair}.png",
                                                                pair, target_r2)
    return files


def _curve_data(train, test, k: int):
    """``(X, Y, Xt, Yt, design, sizes)`` of a Table 1 training dataset's curve (:func:`table1_curves`)."""
    frame = train.frame.sort_values("index")
    ok = frame[frame["status"] == "ok"]
    X, Y = ok[list(INPUTS)].to_numpy(dtype=float), ok[list(OUTPUTS)].to_numpy(dtype=float)
    Xt, Yt = test.xy(INPUTS, OUTPUTS)
    history = (train.metadata.get("adaptive") or {}).get("history")
    design = "lhs" if history is None else "adaptive"
    # sizes count oracle points; with failed solves the ok rows up to a size are fewer
    n_ok_before = np.cumsum((frame["status"] == "ok").to_numpy())
    steps = None if history is None else [int(n_ok_before[h["n_points"] - 1]) for h in history]
    return X, Y, Xt, Yt, design, curve_sizes(len(ok), steps, k=k)


def table1_curves(pair: str, train, test, families: Sequence[str], table: pd.DataFrame, *, box=None,
                  params: Mapping[str, dict] | None = None, k: int = 3, warm: bool = True) -> pd.DataFrame:
    """The learning curve of a Table 1 training dataset: the adaptive rounds' sizes when the dataset is adaptive,
    else ``k`` nested prefixes of the Latin hypercube; the full size is taken from Table 1's own fits; ``warm`` as
    in :func:`learning_curve`."""
    X, Y, Xt, Yt, design, sizes = _curve_data(train, test, k)
    known = table.assign(pair=pair, design=design, n=len(X))[list(COLUMNS)]
    return learning_curve(pair, design, X, Y, Xt, Yt, sizes, families, box=box, params=params, known=known,
                          warm=warm)


COLD_FAMILIES = ("mlp",)
"""Families whose curve fits start cold at every size (no :data:`WARM` entry): each size is a fit of its own."""


def table1_curve_parts(train, test, families: Sequence[str], k: int = 3) -> list[tuple[tuple, tuple]]:
    """The independent parts of :func:`table1_curves` below the full size (which Table 1's own fits give), as
    ``(families, sizes)``: each size of a :data:`COLD_FAMILIES` family alone, the other families over every size
    together (the GP's warm start runs from size to size). :func:`table1_curve_part` fits one part anywhere, and
    :func:`merge_curve_parts` puts them together as :func:`table1_curves` gives them."""
    sizes = _curve_data(train, test, k)[5][:-1]
    cold = tuple(f for f in families if parse_family(f)[0] in COLD_FAMILIES)
    rest = tuple(f for f in families if f not in cold)
    parts = [((f,), (n,)) for n in sizes[::-1] for f in cold]  # the largest first: the longest jobs first
    return parts + ([(rest, tuple(sizes))] if rest and sizes else [])


def table1_curve_part(pair: str, train, test, families: Sequence[str], sizes: Sequence[int], *, box=None,
                      params: Mapping[str, dict] | None = None, k: int = 3, warm: bool = True) -> pd.DataFrame:
    """One part of :func:`table1_curves` (:func:`table1_curve_parts`): its families fitted at its sizes."""
    X, Y, Xt, Yt, design, _ = _curve_data(train, test, k)
    return learning_curve(pair, design, X, Y, Xt, Yt, sizes, families, box=box, params=params, warm=warm)


def merge_curve_parts(pair: str, train, test, families: Sequence[str], table: pd.DataFrame, parts, k: int = 3
                      ) -> pd.DataFrame:
    """The rows of :func:`table1_curves` from its parts (:func:`table1_curve_part`) and Table 1's own scores at
    the full size (``table``): by size, then in the order of ``families``."""
    X, _, _, _, design, _ = _curve_data(train, test, k)
    known = table.assign(pair=pair, design=design, n=len(X))[list(COLUMNS)]
    rows = pd.concat([*[p for p in parts if len(p)], known], ignore_index=True)
    rank = rows["family"].map({f: i for i, f in enumerate(families)})
    order = np.lexsort((rank.to_numpy(), rows["n"].to_numpy()))  # stable: outputs keep their order
    return rows.iloc[order].reset_index(drop=True)[list(COLUMNS)]
