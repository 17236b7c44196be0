"""flexid from Python: online payload identification for flexible arms.

The same engine as the ``flexid`` command line (one Rust library behind
both), on NumPy arrays and without a process::

    import flexid
    m = flexid.Model.from_file("lab_arm")          # a file, or a shipped name
    sim = flexid.simulate(m, payload=0.1, plant="distributed:5", noise_var=1e-5)
    est = flexid.estimate(m, sim.t, sim.theta_m, sim.gamma_c)
    print(sim.estimate_kg, est.estimate_kg)

Every number equals the CLI's on the same input, bit for bit: ``simulate``
is ``flexid simulate``, ``estimate`` is ``flexid estimate``, ``reproduce``
is ``flexid reproduce --json``. Long runs release the GIL; the objects are
safe to use from several threads.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Iterable, List, Optional

import numpy as np

from . import _flexid
from ._flexid import Estimator, ModelError

__all__ = [
    "Model",
    "ModelError",
    "Estimator",
    "SimulationResult",
    "EstimateResult",
    "simulate",
    "estimate",
    "reproduce",
    "__version__",
]

__version__ = _flexid.__version__

# Designed outer loops are kept between runs, as the CLI keeps them, keyed
# by this extension module's file (``FLEXID_CACHE=off`` turns it off).
_flexid._enable_cache(_flexid.__file__)


def _arrays(value: Any) -> Any:
    """JSON → Python with every list of numbers (a polynomial, a section, a
    vector) as a float64 NumPy array; exact fractions stay strings."""
    if isinstance(value, dict):
        return {k: _arrays(v) for k, v in value.items()}
    if isinstance(value, list):
        if value and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in value
        ):
            return np.asarray(value, dtype=np.float64)
        if value and all(isinstance(x, list) for x in value):
            rows = [_arrays(x) for x in value]
            if all(isinstance(r, np.ndarray) for r in rows) and len(
                {r.shape for r in rows}
            ) == 1:
                return np.stack(rows)
            return rows
        return [_arrays(x) for x in value]
    return value


class Model:
    """A validated model file (the beam, the filter, the estimator, the
    controller). Construct with :meth:`from_file` or :meth:`from_toml`;
    errors raise :class:`ModelError` naming the file, line:column, key and
    reason."""

    __slots__ = ("_native",)

    def __init__(self, native: "_flexid.Model") -> None:
        self._native = native

    @staticmethod
    def from_file(path: "str | Any") -> "Model":
        """Reads a model file, or a shipped model's name (``flexid models``)."""
        return Model(_flexid.Model.from_file(str(path)))

    @staticmethod
    def from_toml(text: str, name: str = "model") -> "Model":
        """Reads a model from TOML text; ``name`` labels it in messages."""
        return Model(_flexid.Model.from_toml(text, name))

    @property
    def name(self) -> str:
        """The model's name."""
        return self._native.name

    @property
    def file(self) -> str:
        """The file (or label) it was read from."""
        return self._native.file

    @property
    def period(self) -> float:
        """The sampling period T, s."""
        return self._native.period

    @property
    def method(self) -> str:
        """The file's estimator: ratio, lsq, iv or oe."""
        return self._native.method

    def derive(self) -> Dict[str, Any]:
        """What ``flexid derive --json`` prints: A_n, the g_ij, the
        estimator's paths, the discrete sections and the bank. Polynomials
        and sections are NumPy arrays, exact fractions strings."""
        return _arrays(json.loads(self._native.derive_json()))

    def discretize(self, method: Optional[str] = None) -> Dict[str, Any]:
        """The discrete estimator with ``method`` (paper, tustin or zoh;
        default the file's): ``sections`` maps each path (n_theta, n_gamma,
        d_theta, d_gamma) to an array of rows ``[b0, b1, b2, a0, a1, a2]``;
        ``bank`` holds the output-error bank (or None)."""
        doc = json.loads(self._native.discretize_json(method))
        out = _arrays(doc)
        # Every path as rows of six, an absent path as shape (0, 6).
        out["sections"] = {
            k: np.asarray(v, dtype=np.float64).reshape(-1, 6)
            for k, v in doc["sections"].items()
        }
        if doc.get("bank"):
            out["bank"]["sections"] = np.asarray(
                doc["bank"]["sections"], dtype=np.float64
            ).reshape(-1, 6)
        return out

    def estimator(self, estimator: Optional[str] = None, float: str = "f64") -> Estimator:
        """A stateful runtime estimator: ``update(theta_m, gamma_c)``,
        ``update_many(theta_m, gamma_c)``, ``reset()``, ``rearm()``,
        ``status``. ``float`` is ``"f64"`` or ``"f32"`` (the firmware's)."""
        return self._native.estimator(estimator, float)

    def __repr__(self) -> str:
        return f"Model(name={self.name!r}, file={self.file!r})"


class _Result:
    """A report (the CLI's JSON fields as attributes) and sampled signals."""

    def __init__(self, report: Dict[str, Any], signals: Dict[str, np.ndarray]) -> None:
        self.report = report
        self.signals = signals

    def __getattr__(self, name: str) -> Any:
        if name in ("report", "signals"):
            raise AttributeError(name)
        if name in self.signals:
            return self.signals[name]
        if name in self.report:
            return self.report[name]
        raise AttributeError(
            f"{type(self).__name__} has no field {name!r} "
            f"(report: {sorted(self.report)}; signals: {sorted(self.signals)})"
        )

    def __dir__(self) -> Iterable[str]:
        return [*super().__dir__(), *self.report, *self.signals]

    def __repr__(self) -> str:
        keys = ("model", "estimate_kg", "converged", "time_s")
        inner = ", ".join(f"{k}={self.report[k]!r}" for k in keys if k in self.report)
        return f"{type(self).__name__}({inner})"


class SimulationResult(_Result):
    """:func:`simulate`'s result: the fields of ``flexid simulate --json``
    (``estimate_kg``, ``error_pct``, ``converged``, ``time_s``, …) and the
    signals ``t``, ``theta_m_ref``, ``theta_m``, ``theta_t``, ``gamma_c``,
    ``n``, ``d``, ``estimate``, ``std`` (NumPy arrays, one entry per sample)."""


class EstimateResult(_Result):
    """:func:`estimate`'s result: the fields of ``flexid estimate --json``
    and the per-sample ``t``, ``n``, ``d``, ``estimate``, ``std``."""


def simulate(
    model: Model,
    payload: float,
    plant: str = "single",
    loop: str = "open",
    reference: str = "ramp:1",
    duration: float = 2.0,
    noise_var: float = 0.0,
    seed: int = 0,
    damping: Optional[float] = 0.0,
    estimator: Optional[str] = None,
    float: str = "f64",
    encoder_step: Optional[float] = None,
) -> SimulationResult:
    """One maneuver of the model's arm with the runtime's estimator in the
    loop, as ``flexid simulate``: ``plant`` single | lumped:N |
    distributed:K; ``loop`` open | pd | adaptive; ``reference`` ramp:RATE |
    step:ANGLE; white noise of variance ``noise_var`` on Γc; ``damping`` ζ
    of every plant mode (None: the model's ``beam.damping``, as the CLI
    without ``--damping``); ``encoder_step`` the encoder's quantum, rad."""
    report, signals = _flexid.simulate(
        model._native,
        payload,
        plant,
        loop,
        reference,
        duration,
        noise_var,
        seed,
        damping,
        estimator,
        float,
        encoder_step,
    )
    return SimulationResult(json.loads(report), dict(signals))


def estimate(
    model: Model,
    t: np.ndarray,
    theta_m: np.ndarray,
    gamma_c: np.ndarray,
    estimator: Optional[str] = None,
    float: str = "f64",
    period_tolerance: Optional[float] = None,
) -> EstimateResult:
    """The runtime estimator over a recorded trace, as ``flexid estimate``
    (equal to it bit for bit on the same samples): 1-D float64 arrays of
    equal length, finite, ``t`` in s at the model's period."""
    args = [model._native, t, theta_m, gamma_c, estimator, float]
    if period_tolerance is not None:
        args.append(period_tolerance)
    report, signals = _flexid.estimate(*args)
    return EstimateResult(json.loads(report), dict(signals))


def reproduce(
    tables: Iterable[str], seeds: Optional[int] = None, duration: float = 2.0
) -> Dict[str, List[Dict[str, Any]]]:
    """The paper's tables, as ``flexid reproduce --json`` (no files
    written): a dict from table name ("2" … "6+", "7", "8", "8+", "8d",
    "9r", "pp", "arms") to its rows, each a dict (table pp: a one-row list
    with its summary). ``seeds`` Monte Carlo seeds, or family arms for
    "arms" (default: the CLI's, 2000 seeds and 100 arms)."""
    doc = json.loads(
        _flexid.reproduce(list(tables), None if seeds is None else int(seeds), duration)
    )
    out: Dict[str, List[Dict[str, Any]]] = {}
    for t in doc["tables"]:
        out[t["table"]] = t["rows"] if "rows" in t else [t["summary"]]
    return out
