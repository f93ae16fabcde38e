"""dcoupling: distance-coupled position and formation control, for numpy users.

The same library as the ``dcoupling`` command line, so the same scenario gives the same
numbers, to the last bit.

Conventions
-----------
* Arrays are float64 numpy arrays with **points as rows** (as scipy.spatial does):
  anchors ``(p, n)``, a formation ``(m, n)``, a trajectory ``(steps, m, n)``.
  Any array-like is accepted (lists, tuples, other dtypes are converted).
* A wrong shape raises ``ValueError`` naming the argument, the expected and the given
  shape. Scenario problems raise :class:`InputError` (a ``ValueError``) with ``.file``,
  ``.line``, ``.column``, ``.key`` and the command line's message.
* Copies: inputs are read without a copy when they are C-contiguous float64 arrays
  (``Estimator.estimate``'s distances), otherwise converted once. Every array returned is
  new and owned by the caller (simulation arrays are handed over without a further copy).
* Long calls (:func:`simulate`, :func:`sweep`, large ``Estimator.estimate`` batches) run
  without the GIL and stop on Ctrl-C (``KeyboardInterrupt``) within about 50 ms (a
  simulation estimated to take only a few milliseconds runs to its end first).
* Units: distances and positions in the scenario's length unit (metres for
  localization), time in the scenario's time unit (``simulation.dt``), angles in degrees.
"""

import csv as _csv
import io as _io
import json as _json
import math as _math
import os as _os
import warnings as _warnings

import numpy as _np

from ._core import Estimator, InputError, Result, Scenario, kabsch
from . import _core

__all__ = [
    "Estimator",
    "InputError",
    "Result",
    "Scenario",
    "kabsch",
    "load_scenario",
    "scenario_from_dict",
    "simulate",
    "predict",
    "sweep",
    "locate",
]

__version__ = "0.1.0"


def load_scenario(path):
    """Read and validate a scenario file (YAML, docs/scenarios.md).

    Parameters
    ----------
    path : str or os.PathLike
        The scenario file, as given to ``dcoupling run``.

    Returns
    -------
    Scenario
        Read-only attributes: ``task``, ``seed``, ``dimension``, ``agent_count``,
        ``simulation`` (dict), ``noise`` (dict), ``gain``, ``pairs``; homing: ``anchors``
        (p, n), ``true_anchors`` (p, n), ``anchor_error``, ``starts`` / ``targets``
        (agents, n); formation: ``formation`` (m, n), ``law``, ``edges``, ``start``,
        ``start_positions`` (m, n).

    Raises
    ------
    InputError
        With ``.file``, ``.line``, ``.column``, ``.key`` and the command line's message.
    """
    return _core.load_scenario(_os.fspath(path))


def _plain(value, where):
    """Mapping values -> JSON-ready Python values (numpy arrays and scalars included)."""
    if isinstance(value, _np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, _np.generic):
        return _plain(value.item(), where)
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                error = InputError(f"<dict>: {where or '(top level)'}: expected text keys, got {key!r}")
                error.file, error.line, error.column, error.key = "<dict>", 0, 0, where
                raise error
            out[key] = _plain(item, f"{where}.{key}" if where else key)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, float) and not _math.isfinite(value):
        return str(value)  # the loader reports it as "expected a finite number, got the text 'nan'"
    return value


def scenario_from_dict(mapping, name="<dict>"):
    """Build a scenario from a mapping with the keys of a scenario file.

    The mapping is written as JSON text (JSON is YAML, numbers in round-trip form) and
    read by the same loader as :func:`load_scenario`, so the keys, defaults and checks are
    exactly those of docs/scenarios.md. numpy arrays are accepted as values (points as
    rows, like the files' lists of points).

    Parameters
    ----------
    mapping : dict
        For example ``{"task": "formation", "formation": X_eq, "start": {"perturbation":
        0.5}, "controller": {"gain": -5}}``.
    name : str
        Used as the file name in messages and in the summary's ``scenario`` field.

    Raises
    ------
    InputError
        ``.key`` names the offending key path (``.line``/``.column`` point into the
        generated text: one key per line, in the mapping's order).
    """
    if not isinstance(mapping, dict):
        raise TypeError(f"mapping: expected a dict of scenario keys, got {type(mapping).__name__}")
    text = _json.dumps(_plain(mapping, ""), indent=1, allow_nan=False)
    return _core._scenario_from_text(text, str(name))


def simulate(scenario, seed=None, record=True):
    """Simulate a scenario, as ``dcoupling run`` does (same numbers, to the last bit).

    Runs without the GIL; Ctrl-C raises ``KeyboardInterrupt`` within about 50 ms.

    Parameters
    ----------
    scenario : Scenario
        From :func:`load_scenario` or :func:`scenario_from_dict`.
    seed : int, optional
        Replaces the scenario's ``seed`` (start perturbation and range noise).
    record : bool
        False skips the arrays (``t``, ``positions`` ... are None); the summary stays.

    Returns
    -------
    Result
        ``t`` : (steps,) sample times (every ``record_every``-th step and the final state).
        ``positions`` : (steps, m, n) true positions x(t).
        ``estimates`` : (steps, m, n) the estimate each controller used at t (None for the
        gradient formation law, which estimates nothing).
        ``metric`` : homing: V = |x - x*|^2 per agent, (steps, m); formation: the formation
        error W (eq:formation_error), (steps,). ``metric_name`` is "V" or "W".
        ``recorded`` : homing only, (steps, m) bool: agents run and stop independently;
        where an agent has no sample (it had stopped) its entries are NaN.
        ``status`` : "converged", "max_time" or "diverged"; ``steps``, ``time``.
        ``summary`` : dict with exactly the keys and values of summary.json (built on
        first access, from the same function that writes the file).

    Units: times in the scenario's time unit (``simulation.dt``), positions in its length
    unit, V in length^2, W in length.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    return _core._simulate(scenario, seed, bool(record))


def predict(scenario):
    """What the linear analysis predicts, before simulating.

    Returns
    -------
    dict or None
        summary.json's ``prediction``: ``verdict`` (``stable`` | ``marginal`` |
        ``unstable``), ``stable``, ``integrator_stable``, ``largest_stable_dt``.
        Homing also has ``eigenvalues`` of C T^T as [re, im] pairs, ``closed_loop_matrix``,
        ``estimate_offset``, ``equilibrium``; formation the linearisation that decides
        (at X_eq, or at R X_eq + r for a rotated start). None for a formation with
        n m > 400 (the command line leaves it out then too).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    return _core._predict(scenario)


def sweep(scenario, rotations=None, perturbations=None, trials=100, threads=None, seed=None):
    """Region of attraction by seeded trials, as ``dcoupling sweep`` (same counts as roa.csv).

    Trial t at grid point (i, j) is seeded by (seed, i, j, t) alone, so the counts are the
    same for every thread count. Runs without the GIL; Ctrl-C raises KeyboardInterrupt.

    Parameters
    ----------
    rotations : (from, to, step), degrees, optional
        Homing: the anchors' rotation; formation: the start's rotation about the origin.
        ``to`` is included (to rounding), like ``--rotations FROM:TO:STEP``.
    perturbations : (from, to, step), optional
        Start perturbation sizes (length units).
    trials : int
        Trials per grid point.
    threads : int, optional
        Worker threads (default: all cores).
    seed : int, optional
        Base seed (default: the scenario's).

    Returns
    -------
    dict of numpy arrays, one entry per grid point (rotation-major), the columns of
    roa.csv: ``rotation_deg`` (when swept), ``perturbation`` (when swept), ``trials``,
    ``converged``, ``diverged``, ``undecided`` (int64), ``diverged_fraction`` (float64),
    ``predicted_stable`` (bool), ``prediction`` (the verdict: stable | marginal | unstable).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    return _core._sweep(scenario, rotations, perturbations, int(trials), threads, seed)


# ---------------------------------------------------------------------------------------
# Localization: the `dcoupling locate` stream, fed with columns instead of files.
# (Survey and tracking, `dcoupling.survey(...)` and `locate(..., track=True)`, go here
# once the localization commands have them: same route, a new _core entry per stream.)

_RANGE_COLUMNS = ("t", "epoch", "anchor_id", "tag_id", "range", "gt_x", "gt_y", "gt_z")


def _columns(table, name, allowed):
    """A structured array, a dict of columns or a (pandas) DataFrame -> {column: list}."""
    if isinstance(table, _np.ndarray) and table.dtype.names:
        columns = {key: table[key] for key in table.dtype.names}
    elif hasattr(table, "keys") and hasattr(table, "__getitem__"):
        columns = {str(key): table[key] for key in table.keys()}
    else:
        raise ValueError(f"{name}: expected a structured array or a dict of columns "
                         f"({', '.join(allowed)}), got {type(table).__name__}")
    lengths = {key: len(_np.atleast_1d(_np.asarray(col))) for key, col in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{name}: expected columns of one length, got {lengths}")
    return {key: _np.atleast_1d(_np.asarray(col)) for key, col in columns.items() if key in allowed}


def _csv_text(columns):
    """Columns -> CSV text; floats in shortest round-trip form (repr), so nothing changes."""
    names = list(columns)
    out = _io.StringIO()
    out.write(",".join(names) + "\n")
    cells = []
    for key in names:
        col = columns[key]
        if col.dtype.kind == "f":
            cells.append(["" if _math.isnan(v) else repr(v) for v in col.tolist()])
        else:
            cells.append([str(v) for v in col.tolist()])
    for row in zip(*cells):
        out.write(",".join(row) + "\n")
    return out.getvalue()


def _anchor_text(anchors):
    if isinstance(anchors, _np.ndarray) and anchors.dtype.names or isinstance(anchors, dict):
        return _csv_text(_columns(anchors, "anchors", ("anchor_id", "x", "y", "z")))
    points = _np.asarray(anchors, dtype=_np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f"anchors: expected an array of shape (p, 2) or (p, 3), got shape {points.shape}")
    columns = {"anchor_id": _np.arange(len(points))}
    for k, axis in enumerate("xyz"[: points.shape[1]]):
        columns[axis] = points[:, k]
    return _csv_text(columns)


def locate(anchors, ranges, height=None, bias=None, dimension=None, refine=False, weights=None,
           epochs=None, times=None, min_flatness=0.05, skip_bad=False):
    """Locate tags from ranges to known anchors, as ``dcoupling locate`` (same rows, same numbers).

    One position per (epoch, tag) from the anchors that reported in that epoch: the
    all-pairs distance-coupled estimate (eq:distance-coupled_position), optionally refined
    by Gauss-Newton. See docs/localization.md.

    Parameters
    ----------
    anchors : (p, 2) or (p, 3) array (ids 0 .. p-1), or columns ``anchor_id, x, y[, z]``
        Metres.
    ranges : structured array or dict of columns
        The ranges CSV's columns: ``t, anchor_id, range`` and optionally ``epoch``,
        ``tag_id``, ``gt_x, gt_y[, gt_z]`` (metres; NaN truth = no truth on that row).
    height : float, optional
        Known tag height Z: solve x, y in the plane (``--height``).
    bias : columns ``anchor_id, tag_id, bias``, optional
        Per-pair range bias (metres) subtracted first (``--bias``).
    dimension : 2 or 3, optional
        Coordinates to solve (default: the anchors'; 2 with ``height``).
    refine : bool
        Gauss-Newton on the range residuals (``--refine``).
    weights : columns ``anchor_id, sigma``, optional
        Range standard deviation per anchor for the refinement (``--weights``).
    epochs, times : "FROM:TO" text, optional
        Keep these epochs / first-row times (``--epochs``, ``--time``).
    skip_bad : bool
        Skip bad rows (counted, warned) instead of raising InputError.

    Returns
    -------
    (positions, summary)
        positions: dict of numpy columns as the command writes them: ``t``, ``epoch``,
        ``tag_id`` (str), ``x``, ``y`` [, ``z``], with refine ``x_linear`` ...; with truth
        ``err`` (and ``err_linear``), NaN where a row has no truth. summary: dict (the
        ``--summary`` JSON). Warnings (skipped epochs, missing biases) go to
        ``warnings.warn``.
    """
    anchor_csv = _anchor_text(anchors)
    range_csv = _csv_text(_columns(ranges, "ranges", _RANGE_COLUMNS))
    bias_csv = None if bias is None else _csv_text(_columns(bias, "bias", ("anchor_id", "tag_id", "bias")))
    weights_csv = None if weights is None else _csv_text(_columns(weights, "weights", ("anchor_id", "sigma")))
    text, summary, messages = _core._locate_csv(
        anchor_csv, range_csv, bias_csv, weights_csv, None if height is None else float(height),
        0 if dimension is None else int(dimension), bool(refine), float(min_flatness),
        epochs or "", times or "", bool(skip_bad))
    for message in messages:
        _warnings.warn(message, stacklevel=2)
    rows = list(_csv.reader(_io.StringIO(text)))
    header, body = rows[0], rows[1:]
    positions = {}
    for k, key in enumerate(header):
        values = [row[k] for row in body]
        if key == "tag_id":
            positions[key] = _np.array(values, dtype=str)
        elif key == "epoch":
            positions[key] = _np.array([int(v) for v in values], dtype=_np.int64)
        else:
            positions[key] = _np.array([float(v) if v else _math.nan for v in values], dtype=_np.float64)
    return positions, _json.loads(summary)
