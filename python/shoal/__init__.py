"""shoal from Python: scenarios, runs, sweeps and the generated kernels.

A thin layer over the Rust library (the native module ``shoal._shoal``): a ``Scenario`` is its
TOML text, ``run`` gives the same numbers as ``shoal run`` (``summary.json`` and
``trajectory.csv``), ``sweep`` the same grid as ``shoal sweep``, and ``shoal.kernels`` calls the
kernels generated from the model files over numpy arrays.
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Sequence

import numpy as np

from . import _shoal
from ._shoal import GeometryError, KernelError, ScenarioError, SimulationError, SweepError

__all__ = [
    "Scenario",
    "Result",
    "run",
    "sweep",
    "models",
    "kernels",
    "geometry",
    "gait",
    "optimize",
    "GeometryError",
    "ScenarioError",
    "SweepError",
    "SimulationError",
    "KernelError",
]
__version__ = _shoal.__version__


class Scenario:
    """A scenario file's text, checked (as ``shoal run`` checks it) when it is made."""

    __slots__ = ("_text", "_label", "name", "description")

    def __init__(self, text: str, label: str = "<string>") -> None:
        self._text = text
        self._label = label
        self.name, self.description = _shoal.scenario_check(label, text)

    @classmethod
    def from_toml(cls, path_or_text: str | os.PathLike[str]) -> "Scenario":
        """A scenario from a file path, or from TOML text (anything with a newline or ``=``
        that is not an existing file)."""
        s = os.fspath(path_or_text)
        if "\n" not in s and os.path.isfile(s):
            with open(s, encoding="utf-8") as f:
                return cls(f.read(), s)
        if "\n" not in s and "=" not in s:
            raise ScenarioError(f"{s}: no such file (and not TOML text)")
        return cls(s)

    def with_values(self, values: Mapping[str, float]) -> "Scenario":
        """A copy with dotted keys set, as ``shoal sweep`` sets them:
        ``{"robots.1.joint.phase": 1.2}``."""
        text = _shoal.scenario_with_values(
            self._label, self._text, {k: float(v) for k, v in values.items()}
        )
        return Scenario(text, self._label)

    def to_toml(self) -> str:
        """The scenario's TOML text."""
        return self._text

    @property
    def path(self) -> str:
        """The file it came from (``<string>`` for text)."""
        return self._label

    def __reduce__(self):  # pickled through its TOML
        return (Scenario, (self._text, self._label))

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, path={self._label!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and other._text == self._text

    def __hash__(self) -> int:
        return hash(self._text)


class Result:
    """A finished run. ``t`` [rows], ``columns`` [cols] and ``array`` [rows x cols] are numpy
    arrays (``array``'s columns are ``trajectory.csv``'s, ``t`` its first); ``final``,
    ``diagnostics`` and ``to_dict()`` are ``summary.json``'s."""

    __slots__ = ("t", "columns", "array", "_summary")

    def __init__(self, t: np.ndarray, columns: Sequence[str], array: np.ndarray, summary: dict):
        self.t = t
        self.columns = np.asarray(columns, dtype=str)
        self.array = array
        self._summary = summary

    @property
    def name(self) -> str:
        return self._summary["name"]

    @property
    def final(self) -> dict[str, float]:
        """The last row, by column name (``summary.json``'s ``final``)."""
        return dict(self._summary["final"])

    @property
    def diagnostics(self) -> dict[str, Any]:
        """``summary.json``'s ``diagnostics``."""
        return dict(self._summary["diagnostics"])

    @property
    def complete(self) -> bool:
        """False when a budget (max_steps, wall_limit) stopped the run early."""
        return bool(self._summary["complete"])

    def column(self, name: str) -> np.ndarray:
        """One column of ``array`` (a view, not a copy)."""
        idx = np.flatnonzero(self.columns == name)
        if idx.size == 0:
            raise KeyError(f"no column {name!r}; the columns: {', '.join(self.columns)}")
        return self.array[:, int(idx[0])]

    def to_dict(self) -> dict[str, Any]:
        """``summary.json`` as a dict (the same keys and values)."""
        return json.loads(json.dumps(self._summary))

    def to_pandas(self):
        """The trajectory as a ``pandas.DataFrame`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame(self.array, columns=list(self.columns))

    def to_polars(self):
        """The trajectory as a ``polars.DataFrame`` (needs polars)."""
        try:
            import polars as pl
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_polars needs polars: pip install polars") from e
        return pl.DataFrame(self.array, schema=list(self.columns), orient="row")

    def __repr__(self) -> str:
        return f"Result({self.name!r}, {self.array.shape[0]} rows x {self.array.shape[1]} columns)"


def _scenario(s: Scenario | str | os.PathLike[str]) -> Scenario:
    return s if isinstance(s, Scenario) else Scenario.from_toml(s)


def run(scenario: Scenario | str | os.PathLike[str]) -> Result:
    """Run a scenario (a ``Scenario``, a path or TOML text). The GIL is released while it runs;
    Ctrl-C interrupts it (KeyboardInterrupt)."""
    sc = _scenario(scenario)
    t, columns, array, summary = _shoal.run(sc._label, sc._text)
    return Result(t, columns, array, json.loads(summary))


def _param_spec(path: str, spec: Any) -> str:
    if isinstance(spec, str):
        return f"{path}={spec}"
    lo, hi, n = spec
    return f"{path}={float(lo)!r}:{float(hi)!r}:{int(n)}"


def sweep(
    scenario: Scenario | str | os.PathLike[str],
    params: Mapping[str, Any] | None = None,
    metric: str | None = None,
    threads: int | None = None,
) -> dict[str, np.ndarray]:
    """Run a grid of variants, as ``shoal sweep`` does. ``params`` maps a dotted key to
    ``(lo, hi, n)`` or ``"lo:hi:n"`` (default: the file's ``[sweep]`` section). Returns one
    array per parameter (its path), the metric (its name; NaN where a point has no value) and
    ``status`` ("ok", or why the point has no value), over the grid in row-major order (the
    first parameter varies slowest), and ``shape``, the grid's shape."""
    sc = _scenario(scenario)
    specs = [_param_spec(k, v) for k, v in (params or {}).items()]
    paths, shape, values, mname, mvalues, status = _shoal.sweep(sc._label, sc._text, specs, metric, threads)
    out: dict[str, Any] = {p: values[:, j] for j, p in enumerate(paths)}
    out[mname] = mvalues
    out["status"] = np.asarray(status, dtype=object)
    out["shape"] = tuple(shape)
    return out


def _numeric(d: dict[str, Any]) -> dict[str, Any]:
    """JSON lists of numbers as numpy arrays (``None`` stays ``None``)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, list) and v and all(
            isinstance(x, (int, float)) or (isinstance(x, list) and all(isinstance(y, (int, float)) for y in x))
            for x in v
        ):
            out[k] = np.asarray(v, dtype=float)
        else:
            out[k] = v
    return out


def geometry(
    model: str,
    at: Mapping[str, float] | None = None,
    grid: Mapping[str, tuple[float, float, int]] | None = None,
    params: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """A model's gait-design geometry, as ``shoal geometry``: with ``at`` (one value per shape
    coordinate) the fields at that shape, ``connection`` a ``3 x len(shape)`` array (rows
    ``x, y, theta`` of the body velocity, columns the shape velocities; ``xi = -A rdot``),
    ``curvature`` (two shape variables), ``gamma`` and ``momentum_coefficients`` (mixed
    systems); on the singular set they are ``None``. With ``grid`` (``{name: (lo, hi, n)}`` for
    every shape coordinate) one array per CSV column of ``geometry.csv``, each shaped like the
    grid (the first coordinate varies slowest), NaN on the singular set. Parameters not given
    take their typical values."""
    p = {k: float(v) for k, v in (params or {}).items()}
    if (at is None) == (grid is None):
        raise GeometryError("give at= (one shape) or grid= (a grid), one of them")
    if at is not None:
        d = json.loads(_shoal.geometry_at(model, _ordered(model, at, "at"), p))
        return _numeric(d)
    names = _shape_names(model)
    missing = [n for n in names if n not in grid]
    extra = [n for n in grid if n not in names]
    if missing or extra:
        raise GeometryError(f"grid: give every shape coordinate of {model} ({', '.join(names)}) and no other")
    axes = [(float(grid[n][0]), float(grid[n][1]), int(grid[n][2])) for n in names]
    _, header, values = _shoal.geometry_grid(model, axes, p)
    shape = tuple(a[2] for a in axes)
    return {h: values[:, j].reshape(shape) for j, h in enumerate(header)}


def _shape_names(model: str) -> list[str]:
    for m in models():
        if m["name"] == model:
            if m.get("geometry") is None:
                raise GeometryError(f"model `{model}` declares no [geometry]")
            return list(m["geometry"]["shape"])
    raise GeometryError(f"no model `{model}`")


def _ordered(model: str, at: Mapping[str, float], what: str) -> list[float]:
    names = _shape_names(model)
    missing = [n for n in names if n not in at]
    extra = [n for n in at if n not in names]
    if missing or extra:
        raise GeometryError(f"{what}: give every shape coordinate of {model} ({', '.join(names)}) and no other")
    return [float(at[n]) for n in names]


def gait(scenario: Scenario | str | os.PathLike[str]) -> dict[str, Any]:
    """One cycle of a scenario's gait, as ``shoal gait`` writes ``gait.json``: ``period``,
    ``net_displacement``, ``bvi``, ``stokes``, ``path_length``, ``efficiency``, ... (vectors as
    numpy arrays)."""
    sc = _scenario(scenario)
    return _numeric(json.loads(_shoal.gait(sc._label, sc._text)))


def optimize(
    scenario: Scenario | str | os.PathLike[str],
    params: Mapping[str, tuple[float, float]],
    metric: str,
    maximize: bool = False,
    restarts: int = 1,
    method: str = "nelder-mead",
    max_iters: int = 200,
) -> dict[str, Any]:
    """``shoal optimize``: the best values of the dotted keys ``params`` (``{key: (lo, hi)}``)
    for ``metric`` (a sweep metric or a gait metric), as ``optimum.json``: ``point`` (by key),
    ``value``, ``iterations``, ``evaluations``, ``converged`` and each start's ``restarts``."""
    sc = _scenario(scenario)
    specs = [f"{k}={float(lo)}:{float(hi)}" for k, (lo, hi) in params.items()]
    return json.loads(_shoal.optimize(sc._label, sc._text, specs, metric, maximize, restarts, method, max_iters))


def models() -> list[dict[str, Any]]:
    """Each generated model: its parameters, coordinates, velocities, inputs, kernels and joint
    modes, from the descriptor generated with it."""
    return json.loads(_shoal.models_json())


from . import kernels  # noqa: E402  (needs models())
