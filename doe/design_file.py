"""The design space of the gear system: a TOML design file of variables, scenarios, an objective and constraints.

One level above the contact (docs/design.md): a dynamic run of the gearbox (:func:`dynamics.simulate.simulate`) is
the oracle, its inputs design variables (a gearbox key such as ``mesh.tip_relief_amount``, or an operating
variable ``operating.speed_rpm`` / ``operating.torque_nm``), its outputs the responses of the run
(``<scope>.<quantity>``, e.g. ``planet-ring.peak_to_peak_n``). :func:`load_design` reads and checks a design file
and returns a :class:`DesignSpace`; every error names the key, the value and the rule.

Checks, beyond the types:

- a gearbox variable is a key of the gearbox file format (:data:`dynamics.schema.FIELDS`), numeric, of the
  gearbox's set kind, and its ``unit`` is the schema's unit for the key; both bounds pass the key's rule and
  physical bounds and give a gearbox that can be built (:func:`dynamics.gearbox.with_values` at each bound);
- an operating variable lies inside the gearbox's ``[operating]`` envelope, as do the fixed speed and torques;
- with ``lubrication = "tehl"`` a variable that changes what the film surrogates were trained for (the oil, its
  inlet temperature, the gear material: :data:`TEHL_FIXED_KEYS`) is refused: the surrogates see only the
  contact's R, srr, u_e and w, which the geometry and the load give them, and their training identity
  (:mod:`doe.identity`) holds the rest fixed;
- a response is ``<scope>.<quantity>``, with the scope a mesh of the gearbox (``sun-planet/1``), a pair type
  (``sun-planet``) or ``gearbox``, and the quantity one of :data:`QUANTITIES`.

Values are in the units of the gearbox file: SI, except the keys ending in ``_deg`` [deg], ``_rpm`` [rpm] and
``_nm`` [N m].
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynamics.description import build_gearbox
from dynamics.gearbox import Gearbox, load_gearbox, with_values
from dynamics.geometry import cached_geometry
from dynamics.kinematics import pairs_of
from dynamics.responses import QUANTITIES as RESPONSE_QUANTITIES
from dynamics.schema import FIELDS, GearboxError
from tehl_solver.provenance import content_hash

__all__ = ["DesignError", "DesignVariable", "Scenario", "Objective", "Constraint", "DesignSpace", "load_design",
           "parse_design", "QUANTITIES", "OPERATING_KEYS", "TEHL_FIXED_KEYS", "AGGREGATES", "LUBRICATIONS",
           "DEFAULT_DURATION_S", "OUT_OF_BOX", "aggregate", "scenario_column", "objective_and_constraints"]


class DesignError(ValueError):
    """A design file that is malformed or asks for something the runs cannot do."""


QUANTITIES = RESPONSE_QUANTITIES
"""The quantities of a response (:data:`dynamics.responses.QUANTITIES`): RMS and peak-to-peak of the mesh force
[N], dynamic factor [-], share of time with contact loss [-], smallest film over composite roughness [-] (NaN dry),
mesh power loss [W], efficiency [-]."""
OPERATING_KEYS = {"operating.speed_rpm": "rpm", "operating.torque_nm": "N m"}
"""The operating variables and their units; their bounds must lie in ``[operating]``'s ranges."""
TEHL_FIXED_KEYS = ("lubricant", "oil_inlet_temperature", "material.name", "material.youngs_modulus",
                   "material.poisson_ratio")
"""Gearbox keys that enter the film surrogates' training (the oil, its inlet temperature, the solids' elastic
constants) other than through R, srr, u_e and w: refused as variables when the lubrication is ``tehl``."""
AGGREGATES = ("max", "mean", "min")
"""How a response is reduced over the scenarios."""
LUBRICATIONS = ("dry", "tehl")
OUT_OF_BOX = ("warn", "raise", "clip")
"""What a ``tehl`` run does with film-model queries outside the training box (:mod:`dynamics.lubrication`): the
fractions are always recorded per run; ``raise`` refuses the run (the point is then recorded as failed)."""
DEFAULT_DURATION_S = 0.05
"""Recorded window of each dynamic run [s] when the design file gives none."""

_SENSES = ("minimize", "maximize")
_TOP_KEYS = {"design", "variables", "objective", "constraints"}
_DESIGN_KEYS = {"name", "gearbox", "lubrication", "models", "out_of_box", "speed_rpm", "torques_nm", "duration"}
_VARIABLE_KEYS = {"key", "low", "high", "unit"}
_OBJECTIVE_KEYS = {"response", "over_scenarios", "sense"}
_CONSTRAINT_KEYS = {"response", "over_scenarios", "min", "max"}
_BY_KEY = {f.key: f for f in FIELDS}


@dataclass(frozen=True)
class DesignVariable:
    """One design variable: a gearbox key or an operating variable, its bounds and unit."""

    key: str
    low: float
    high: float
    unit: str

    @property
    def is_operating(self) -> bool:
        return self.key in OPERATING_KEYS

    @property
    def table(self) -> str:
        return self.key.rpartition(".")[0]

    @property
    def name(self) -> str:
        return self.key.rpartition(".")[2]

    def to_dict(self) -> dict:
        return {"key": self.key, "low": self.low, "high": self.high, "unit": self.unit}


@dataclass(frozen=True)
class Scenario:
    """One operating point every design point is run at: sun speed [rpm] and torque [N m] (None: the variable)."""

    speed_rpm: float | None
    torque_nm: float | None

    @property
    def label(self) -> str:
        """``150Nm`` (the suffix of the per-scenario columns), ``var`` when the torque is a design variable."""
        return "var" if self.torque_nm is None else f"{self.torque_nm:g}Nm"


@dataclass(frozen=True)
class Objective:
    """The response to minimise or maximise, reduced over the scenarios."""

    response: str
    over_scenarios: str = "max"
    sense: str = "minimize"

    def to_dict(self) -> dict:
        return {"response": self.response, "over_scenarios": self.over_scenarios, "sense": self.sense}


@dataclass(frozen=True)
class Constraint:
    """``low <= over_scenarios(response) <= high``; a missing bound is None."""

    response: str
    over_scenarios: str
    low: float | None = None
    high: float | None = None

    @property
    def name(self) -> str:
        """Column name of the constraint's value, e.g. ``max(planet-ring.contact_loss_share)``."""
        return f"{self.over_scenarios}({self.response})"

    def margin(self, value: float) -> float:
        """Signed distance to the nearest bound: >= 0 feasible (NaN for a NaN value)."""
        if not math.isfinite(value):
            return math.nan
        parts = [value - self.low] if self.low is not None else []
        parts += [self.high - value] if self.high is not None else []
        return float(min(parts))

    def to_dict(self) -> dict:
        return {"response": self.response, "over_scenarios": self.over_scenarios, "min": self.low, "max": self.high}


def aggregate(values: Sequence[float], how: str) -> float:
    """``max``, ``mean`` or ``min`` of a response over the scenarios (NaN if any scenario is NaN)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        return math.nan
    return float({"max": np.max, "mean": np.mean, "min": np.min}[how](arr))


@dataclass(frozen=True)
class DesignSpace:
    """A checked design file (see :func:`load_design`).

    Attributes
    ----------
    name : str
    gearbox : dynamics.gearbox.Gearbox
        The base gearbox; a design point is a copy with the variables' values (:meth:`gearbox_at`).
    gearbox_file : str or None
        Resolved path of the gearbox file, None for the embedded default.
    lubrication : str
        ``dry`` or ``tehl``.
    models : str or None
        Resolved path of the film surrogates (a Table 1 folder or a registry file) for ``tehl``.
    speed_rpm : float
        Fixed sun speed [rpm] (unless ``operating.speed_rpm`` is a variable).
    torques_nm : tuple of float
        Scenario torques [N m] (empty when ``operating.torque_nm`` is a variable).
    duration : float
        Recorded window of each run [s].
    variables : tuple of DesignVariable
    objective : Objective or None
    constraints : tuple of Constraint
    text : str
        The design file's text (its hash is part of :meth:`content_hash`).
    source : str
        Where the text came from (a path).
    out_of_box : str
        ``warn``, ``raise`` or ``clip`` (:data:`OUT_OF_BOX`): the film models' out-of-box policy of a ``tehl`` design.
    """

    name: str
    gearbox: Gearbox
    gearbox_file: str | None
    lubrication: str
    models: str | None
    speed_rpm: float
    torques_nm: tuple[float, ...]
    duration: float
    variables: tuple[DesignVariable, ...]
    objective: Objective | None
    constraints: tuple[Constraint, ...]
    text: str
    source: str = "<string>"
    out_of_box: str = "warn"

    @property
    def names(self) -> tuple[str, ...]:
        """The variables' keys, in file order (the columns of a design)."""
        return tuple(v.key for v in self.variables)

    @property
    def d(self) -> int:
        return len(self.variables)

    @property
    def bounds(self) -> np.ndarray:
        """(2, d) array: lower bounds in row 0, upper in row 1 (units of the gearbox file)."""
        return np.array([[v.low for v in self.variables], [v.high for v in self.variables]], dtype=float)

    @property
    def scenarios(self) -> tuple[Scenario, ...]:
        """The operating points of each design point (one per torque, or one with the torque variable)."""
        speed = None if "operating.speed_rpm" in self.names else self.speed_rpm
        if "operating.torque_nm" in self.names:
            return (Scenario(speed, None),)
        return tuple(Scenario(speed, t) for t in self.torques_nm)

    @property
    def responses(self) -> tuple[str, ...]:
        """The responses the objective and constraints name (each once, in that order)."""
        names = ([self.objective.response] if self.objective else []) + [c.response for c in self.constraints]
        return tuple(dict.fromkeys(names))

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        """Points of the unit cube (n, d) -> design points (n, d)."""
        lo, hi = self.bounds
        return lo + np.asarray(unit, dtype=float) * (hi - lo)

    def to_unit(self, points: np.ndarray) -> np.ndarray:
        """Design points (n, d) -> the unit cube (a zero-width variable maps to 0)."""
        lo, hi = self.bounds
        width = np.where(hi > lo, hi - lo, 1.0)
        return (np.asarray(points, dtype=float) - lo) / width

    def check_points(self, X) -> np.ndarray:
        """``X`` as an (n, d) float array inside the bounds; a ValueError names the first point outside."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != self.d or X.shape[0] < 1:
            raise ValueError(f"X must have shape (n, {self.d}) with n >= 1, shape {X.shape} was given")
        lo, hi = self.bounds
        bad = ~np.isfinite(X) | (X < lo - 1e-12 * np.abs(lo)) | (X > hi + 1e-12 * np.abs(hi))
        if bad.any():
            i, j = map(int, np.argwhere(bad)[0])
            raise ValueError(f"X[{i}, {j}] ({self.names[j]}) = {X[i, j]!r} lies outside the design's bounds "
                             f"[{lo[j]:g}, {hi[j]:g}]")
        return X

    def gearbox_at(self, x) -> Gearbox:
        """The gearbox of one design point: the base with the gearbox variables' values (validated)."""
        gb = self.gearbox
        tables: dict[str, dict] = {}
        for var, value in zip(self.variables, np.asarray(x, dtype=float), strict=True):
            if not var.is_operating:
                tables.setdefault(var.table, {})[var.name] = float(value)
        for table, values in tables.items():
            gb = _with(gb, table, values)
        return gb

    def operating_at(self, x, scenario: Scenario) -> tuple[float, float]:
        """Sun speed [rpm] and torque [N m] of one design point in one scenario."""
        values = dict(zip(self.names, map(float, np.asarray(x, dtype=float)), strict=True))
        speed = scenario.speed_rpm if scenario.speed_rpm is not None else values["operating.speed_rpm"]
        torque = scenario.torque_nm if scenario.torque_nm is not None else values["operating.torque_nm"]
        return float(speed), float(torque)

    def to_dict(self) -> dict:
        """The checked design as plain data (recorded with datasets and models)."""
        return {"name": self.name, "gearbox_file": self.gearbox_file, "gearbox_hash": self.gearbox.content_hash(),
                "lubrication": self.lubrication, "models": self.models, "out_of_box": self.out_of_box,
                "speed_rpm": self.speed_rpm,
                "torques_nm": list(self.torques_nm), "duration": self.duration,
                "variables": [v.to_dict() for v in self.variables],
                "objective": None if self.objective is None else self.objective.to_dict(),
                "constraints": [c.to_dict() for c in self.constraints]}

    def file_hash(self) -> str:
        """SHA-256 of the design file's text as written."""
        return content_hash(self.text, tag="design-file")

    def content_hash(self) -> str:
        """SHA-256 of what the runs depend on: the checked design (incl. the base gearbox's content hash) and
        the design file's hash."""
        return content_hash({"design": self.to_dict(), "file": self.file_hash()}, tag="design-space")


def load_design(path: str | Path) -> DesignSpace:
    """Read and check a design file (TOML); the gearbox and models paths are relative to the file.

    Raises
    ------
    DesignError
        A missing file, malformed TOML, an unknown or missing key, a wrong type or a value breaking its rule;
        the message names the key, the value and the rule.
    """
    path = Path(path)
    if not path.is_file():
        raise DesignError(f"design file {str(path)!r} does not exist or is not a file")
    return parse_design(path.read_text(), source=str(path), base_dir=path.parent)


def parse_design(text: str, *, source: str = "<string>", base_dir: str | Path = ".") -> DesignSpace:
    """Check design-file text (see :func:`load_design`); relative paths are taken from ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{source}: malformed TOML: {exc}") from None
    _keys(data, _TOP_KEYS, "the top level")
    head = data.get("design")
    if not isinstance(head, dict):
        raise DesignError(f"{source}: missing table [design]")
    _keys(head, _DESIGN_KEYS, "[design]")
    base = Path(base_dir)
    gearbox_file = _resolved(head, "gearbox", base)
    try:
        gearbox = load_gearbox(gearbox_file)
    except GearboxError as exc:
        raise DesignError(f"design.gearbox: {exc}") from None
    lubrication = head.get("lubrication", "dry")
    if lubrication not in LUBRICATIONS:
        raise DesignError(f"design.lubrication must be one of {', '.join(LUBRICATIONS)}, {lubrication!r} was given")
    models = _resolved(head, "models", base)
    if lubrication == "tehl" and models is None:
        raise DesignError("design.models is required with lubrication = \"tehl\" (a Table 1 folder or a registry "
                          "file of film surrogates)")
    out_of_box = _choice(head, "out_of_box", "design", OUT_OF_BOX, "warn")
    variables = _variables(data.get("variables"), gearbox, lubrication)
    speed, torques, duration = _operating(head, gearbox, {v.key for v in variables})
    objective = _objective(data.get("objective"), gearbox, lubrication)
    constraints = _constraints(data.get("constraints", []), gearbox, lubrication)
    return DesignSpace(name=_string(head, "name", "design"), gearbox=gearbox,
                       gearbox_file=None if gearbox_file is None else str(gearbox_file), lubrication=lubrication,
                       models=None if models is None else str(models), speed_rpm=speed, torques_nm=torques,
                       duration=duration, variables=variables, objective=objective, constraints=constraints,
                       text=text, source=source, out_of_box=out_of_box)


def _with(gearbox: Gearbox, table: str, values: Mapping) -> Gearbox:
    """:func:`dynamics.gearbox.with_values`, also for the top-level keys (``table`` ""), validated like a file."""
    if table:
        return with_values(gearbox, table, **values)
    data = copy.deepcopy(gearbox.raw)
    data.update(values)
    new = build_gearbox(data)
    cached_geometry(new)
    return new


def _keys(table: Mapping, valid: set, where: str) -> None:
    for key in table:
        if key not in valid:
            raise DesignError(f"unknown key {key!r} in {where}; valid keys here: {', '.join(sorted(valid))}")


def _string(table: Mapping, key: str, where: str, default: str | None = None) -> str:
    value = table.get(key, default)
    if not isinstance(value, str) or not value:
        raise DesignError(f"{where}.{key} must be a non-empty string, {value!r} was given")
    return value


def _number(table: Mapping, key: str, where: str, default=None) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DesignError(f"{where}.{key} must be a finite number, {value!r} was given")
    return float(value)


def _resolved(head: Mapping, key: str, base: Path) -> Path | None:
    if key not in head:
        return None
    given = Path(_string(head, key, "design"))
    return given if given.is_absolute() else base / given


def _within(key: str, value: float, envelope: Sequence[float], unit: str) -> None:
    low, high = envelope
    if not low <= value <= high:
        raise DesignError(f"{key} = {value:g} {unit} lies outside the gearbox's envelope [{low:g}, {high:g}] {unit}")


def _operating(head: Mapping, gearbox: Gearbox, keys: set) -> tuple[float, tuple[float, ...], float]:
    """The fixed speed, the scenario torques and the duration, checked against ``[operating]``."""
    op = gearbox.raw["operating"]
    speed = _number(head, "speed_rpm", "design", op["speed_rpm"])
    if speed <= 0:
        raise DesignError(f"design.speed_rpm must be positive, {speed!r} was given")
    if "operating.speed_rpm" not in keys:
        _within("design.speed_rpm", speed, op["speed_range_rpm"], "rpm")
    if "operating.torque_nm" in keys:
        if "torques_nm" in head:
            raise DesignError("design.torques_nm must be omitted when operating.torque_nm is a variable (the "
                              "torque of each run is then the variable's value)")
        torques: tuple[float, ...] = ()
    else:
        raw = head.get("torques_nm", [op["torque_nm"]])
        if not isinstance(raw, list) or not raw:
            raise DesignError(f"design.torques_nm must be a non-empty list of torques [N m], {raw!r} was given")
        torques = tuple(_number({"t": t}, "t", f"design.torques_nm[{i}]") for i, t in enumerate(raw))
        for i, t in enumerate(torques):
            _within(f"design.torques_nm[{i}]", t, op["torque_range_nm"], "N m")
        if len(set(torques)) != len(torques):
            raise DesignError(f"design.torques_nm must not repeat a torque, {list(torques)!r} was given")
    duration = _number(head, "duration", "design", DEFAULT_DURATION_S)
    if not 0 < duration <= 10.0:
        raise DesignError(f"design.duration must lie in (0, 10] s, {duration!r} was given")
    return speed, torques, duration


def _variables(raw, gearbox: Gearbox, lubrication: str) -> tuple[DesignVariable, ...]:
    if not isinstance(raw, list) or not raw:
        raise DesignError("the design needs at least one [[variables]] table (key, low, high, unit)")
    out = []
    for i, table in enumerate(raw):
        where = f"variables[{i}]"
        if not isinstance(table, dict):
            raise DesignError(f"{where} must be a table, {table!r} was given")
        _keys(table, _VARIABLE_KEYS, where)
        key = _string(table, "key", where)
        var = DesignVariable(key, _number(table, "low", where), _number(table, "high", where),
                             _string(table, "unit", where))
        if not var.low < var.high:
            raise DesignError(f"{where} ({key}): low must be below high, [{var.low!r}, {var.high!r}] was given")
        _check_variable(var, where, gearbox, lubrication)
        out.append(var)
    keys = [v.key for v in out]
    if len(set(keys)) != len(keys):
        raise DesignError(f"a variable is given twice: {', '.join(k for k in keys if keys.count(k) > 1)}")
    return tuple(out)


def _check_variable(var: DesignVariable, where: str, gearbox: Gearbox, lubrication: str) -> None:
    """A variable's key, unit and bounds against the gearbox schema or the ``[operating]`` envelope."""
    if var.is_operating:
        unit = OPERATING_KEYS[var.key]
        _unit(var, where, unit)
        op = gearbox.raw["operating"]
        envelope = op["speed_range_rpm"] if var.key == "operating.speed_rpm" else op["torque_range_nm"]
        for bound in (var.low, var.high):
            _within(f"{where} ({var.key})", bound, envelope, unit)
        return
    spec = _BY_KEY.get(var.key)
    if spec is None or spec.table == "operating":
        raise DesignError(f"{where}: {var.key!r} is not a gearbox key or an operating variable (operating.speed_rpm, "
                          "operating.torque_nm); see docs/gearbox.md for the keys")
    if spec.type != "number":
        raise DesignError(f"{where}: {var.key!r} is of type {spec.type}; a design variable must be a number key")
    if gearbox.kind not in spec.kinds:
        raise DesignError(f"{where}: {var.key!r} belongs to a {spec.kinds[0]} set, this gearbox is {gearbox.kind}")
    if lubrication == "tehl" and var.key in TEHL_FIXED_KEYS:
        raise DesignError(f"{where}: {var.key!r} cannot be a variable with lubrication = \"tehl\": it changes what "
                          "the film surrogates were trained for (they take only R, srr, u_e and w); fit surrogates "
                          "for each value instead, or run the design dry")
    _unit(var, where, spec.unit)
    for bound in (var.low, var.high):
        try:
            _with(gearbox, spec.table, {spec.name: bound})
        except GearboxError as exc:
            raise DesignError(f"{where} ({var.key}): the bound {bound!r} gives no valid gearbox: {exc}") from None


def _unit(var: DesignVariable, where: str, unit: str) -> None:
    if var.unit != unit:
        raise DesignError(f"{where} ({var.key}): unit must be {unit!r} (the gearbox file's unit of this key), "
                          f"{var.unit!r} was given")


def _check_response(name, where: str, gearbox: Gearbox, lubrication: str) -> str:
    if not isinstance(name, str) or "." not in name:
        raise DesignError(f"{where}.response must be '<scope>.<quantity>', {name!r} was given")
    scope, _, quantity = name.rpartition(".")
    pairs = pairs_of(gearbox)
    meshes = [f"{p}/{k}" for p in pairs for k in range(1, int(gearbox.raw["layout"]["n_sets"]) + 1)]
    if scope not in (*pairs, *meshes, "gearbox"):
        raise DesignError(f"{where}.response {name!r}: scope {scope!r} must be gearbox, a pair "
                          f"({', '.join(pairs)}) or a mesh ({meshes[0]}, ...)")
    if quantity not in QUANTITIES:
        raise DesignError(f"{where}.response {name!r}: quantity {quantity!r} must be one of {', '.join(QUANTITIES)}")
    if quantity == "min_lambda" and lubrication != "tehl":
        raise DesignError(f"{where}.response {name!r}: min_lambda is NaN for a dry run; it needs lubrication = "
                          "\"tehl\"")
    return name


def _choice(table: Mapping, key: str, where: str, valid: Sequence[str], default: str) -> str:
    value = table.get(key, default)
    if value not in valid:
        raise DesignError(f"{where}.{key} must be one of {', '.join(valid)}, {value!r} was given")
    return value


def _objective(raw, gearbox: Gearbox, lubrication: str) -> Objective | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise DesignError(f"objective must be a table, {raw!r} was given")
    _keys(raw, _OBJECTIVE_KEYS, "[objective]")
    response = _check_response(raw.get("response"), "objective", gearbox, lubrication)
    return Objective(response, _choice(raw, "over_scenarios", "objective", AGGREGATES, "max"),
                     _choice(raw, "sense", "objective", _SENSES, "minimize"))


def _constraints(raw, gearbox: Gearbox, lubrication: str) -> tuple[Constraint, ...]:
    if not isinstance(raw, list):
        raise DesignError(f"constraints must be an array of tables ([[constraints]]), {raw!r} was given")
    out = []
    for i, table in enumerate(raw):
        where = f"constraints[{i}]"
        if not isinstance(table, dict):
            raise DesignError(f"{where} must be a table, {table!r} was given")
        _keys(table, _CONSTRAINT_KEYS, where)
        response = _check_response(table.get("response"), where, gearbox, lubrication)
        low = _number(table, "min", where) if "min" in table else None
        high = _number(table, "max", where) if "max" in table else None
        if low is None and high is None:
            raise DesignError(f"{where} ({response}) needs min, max or both")
        if low is not None and high is not None and not low <= high:
            raise DesignError(f"{where} ({response}): min must not exceed max, [{low!r}, {high!r}] was given")
        default = "min" if high is None else "max"
        out.append(Constraint(response, _choice(table, "over_scenarios", where, AGGREGATES, default), low, high))
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise DesignError(f"a constraint is given twice: {', '.join(n for n in names if names.count(n) > 1)}")
    return tuple(out)


def scenario_column(response: str, scenario: Scenario) -> str:
    """Column of a response in one scenario: ``<response>@<label>``, e.g. ``planet-ring.peak_to_peak_n@150Nm``."""
    return f"{response}@{scenario.label}"


def objective_and_constraints(space: DesignSpace, responses_row: Mapping) -> tuple[float, dict[str, float]]:
    """The objective and the constraint values of one design point from its per-scenario responses.

    Parameters
    ----------
    space : DesignSpace
    responses_row : mapping
        At least the columns ``<response>@<label>`` (:func:`scenario_column`) of every scenario, for the
        responses of the objective and the constraints (a row of :func:`doe.design_runs.evaluate_design`).

    Returns
    -------
    (float, dict)
        The objective as the file states it, reduced over the scenarios (NaN without an objective, or if a
        scenario failed), and ``{constraint.name: value}`` (feasible when ``constraint.margin(value) >= 0``).
        The sense is not applied: a maximised objective is returned as it is.
    """
    def reduced(response: str, how: str) -> float:
        cols = [scenario_column(response, s) for s in space.scenarios]
        missing = [c for c in cols if c not in responses_row]
        if missing:
            raise KeyError(f"the responses lack {', '.join(missing)}")
        return aggregate([float(responses_row[c]) for c in cols], how)

    objective = math.nan if space.objective is None else reduced(space.objective.response,
                                                                 space.objective.over_scenarios)
    return objective, {c.name: reduced(c.response, c.over_scenarios) for c in space.constraints}
