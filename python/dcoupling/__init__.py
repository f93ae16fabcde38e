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

import json as _json
import math as _math
import operator as _operator
import os as _os
import warnings as _warnings

import numpy as _np

from ._core import Estimator, InputError, Live, Result, Scenario, kabsch
from . import _core

__all__ = [
    "Estimator",
    "InputError",
    "Live",
    "Result",
    "Scenario",
    "kabsch",
    "load_scenario",
    "scenario_from_dict",
    "simulate",
    "predict",
    "sweep",
    "locate",
    "calibrate",
    "survey",
    "SURVEY_SOLVERS",
    "FORMATION_LAWS",
    "AGENT_BODIES",
]

__version__ = _core.__version__  # CMakeLists.txt project(VERSION)
#: The survey's solvers in this build: "schur" (the default) always, "ceres" when built with Ceres.
SURVEY_SOLVERS = tuple(_core._survey_solvers())
#: The formation laws a scenario's controller.law names, the first the default (the library's list).
FORMATION_LAWS = tuple(_core._formation_laws())
#: The bodies a scenario's agent_model.dynamics names, the first the default (the library's list).
AGENT_BODIES = tuple(_core._agent_bodies())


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
        ``simulation`` (dict), ``noise`` (dict; ``dropout``, ``outliers`` when set), ``gain``, ``pairs``; homing: ``anchors``
        (p, n), ``true_anchors`` (p, n), ``anchor_error``, ``starts`` / ``targets``
        (agents, n); formation: ``formation`` (m, n), ``law``, ``edges``, ``start``,
        ``start_positions`` (m, n).

    Raises
    ------
    InputError
        With ``.file``, ``.line``, ``.column``, ``.key`` and the command line's message.
    """
    return _core.load_scenario(_os.fspath(path))


def _input_error(file, key, message):
    """An InputError named by the key path alone (no line or column: there is no file)."""
    error = InputError(f"{file}: {key + ': ' if key else ''}{message}")
    error.file, error.line, error.column, error.key, error.message = file, 0, 0, key, message
    return error


def _plain(value, where, name):
    """Mapping values -> JSON-ready Python values (numpy arrays and scalars included)."""
    if isinstance(value, _np.ndarray):
        return _plain(value.tolist(), where, name)
    if isinstance(value, _np.generic):
        return _plain(value.item(), where, name)
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise _input_error(name, where or "(top level)", f"expected text keys, got {key!r}")
            out[key] = _plain(item, f"{where}.{key}" if where else key, name)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(item, f"{where}[{i}]", name) for i, item in enumerate(value)]
    if isinstance(value, float) and not _math.isfinite(value):
        raise _input_error(name, where, f"expected a finite number, got {value!r}")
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
        ``.key`` names the offending key path (``controller.gain``, ``agents[0].start[1]``);
        ``.line`` and ``.column`` are 0 (the mapping has no lines).
    """
    if not isinstance(mapping, dict):
        raise TypeError(f"mapping: expected a dict of scenario keys, got {type(mapping).__name__}")
    name = str(name)
    text = _json.dumps(_plain(mapping, "", name), indent=1, allow_nan=False)
    try:
        return _core._scenario_from_text(text, name)
    except InputError as e:
        # The loader's message, without the line and column of a JSON text the caller never saw;
        # a str value is a str, not YAML text "with quotes".
        message = e.message.replace(" (without quotes)", " (a number, not a str)")
        raise _input_error(name, e.key, message) from None


def _whole(value, name, minimum, maximum=None):
    """An int (a numpy integer, or a float that is whole): 1.5 is refused, never truncated."""
    whole = None
    if not isinstance(value, bool):
        try:
            whole = _operator.index(value)
        except TypeError:
            if isinstance(value, (float, _np.floating)) and _math.isfinite(value) and float(value).is_integer():
                whole = int(value)
    if whole is None:
        raise ValueError(f"{name}: expected a whole number, got {value!r}")
    if whole < minimum or (maximum is not None and whole > maximum):
        bound = f"from {minimum} to {maximum}" if maximum is not None else f">= {minimum}"
        raise ValueError(f"{name}: expected a whole number {bound}, got {whole}")
    return whole


_SEED_MAX = 2**64 - 1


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
        ``states`` : (steps, m, c) the agent model's extra state, named by ``state_names``
        as trajectory.csv's columns: ``vx, vy[, vz]`` (double integrator) or ``heading``
        (unicycle, degrees); None for a single integrator.
        ``status`` : "converged", "max_time" or "diverged"; ``steps``, ``time``.
        ``summary`` : dict with exactly the keys and values of summary.json (built on
        first access, from the same function that writes the file).

    Units: times in the scenario's time unit (``simulation.dt``), positions in its length
    unit, V in length^2, W in length.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    seed = None if seed is None else _whole(seed, "seed", 0, _SEED_MAX)
    return _core._simulate(scenario, seed, bool(record))


def predict(scenario):
    """What the linear analysis predicts, before simulating.

    Returns
    -------
    dict
        summary.json's ``prediction``: ``verdict`` (``stable`` | ``marginal`` |
        ``unstable`` | ``unknown``), ``stable``, ``integrator_stable``,
        ``integrator_verdict``, ``largest_stable_dt``.
        Homing also has ``eigenvalues`` of C T^T as [re, im] pairs, ``closed_loop_matrix``,
        ``estimate_offset``, ``equilibrium``; formation the linearisation that decides
        (at X_eq, or at R X_eq + r for a rotated start). ``unknown`` only where nothing
        was computed (a gradient group with n m > 400), with the ``reason``.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    return _core._predict(scenario)


def sweep(scenario, rotations=None, perturbations=None, trials=100, threads=None, seed=None, vary=None):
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
    vary : dict {key: (from, to, step)}, optional
        Any numeric scenario key (``noise.magnitude``, ``control.period``,
        ``agent_model.damping``, ``agents[0].start[1]``), as ``--vary KEY=FROM:TO:STEP``:
        the scenario's YAML is read again with each value written in, so every value gets
        the key's own checks. At most two axes in all, counting rotations and perturbations.
    trials : int
        Trials per grid point.
    threads : int, optional
        Worker threads (default: all cores).
    seed : int, optional
        Base seed (default: the scenario's).

    Returns
    -------
    dict of numpy arrays, one entry per grid point (first axis slowest), the columns of
    roa.csv: ``rotation_deg`` (when swept), one per ``vary`` key named by its path (float64),
    ``perturbation`` (when swept), ``trials``,
    ``converged``, ``diverged``, ``undecided`` (int64), ``diverged_fraction`` (float64),
    ``predicted_stable`` (bool), ``prediction`` (the verdict: stable | marginal | unstable |
    unknown, the last only where nothing was computed); with ``safety:`` also
    ``deadlock_trials``, ``deadlock_rate``, ``collision_trials``, ``collision_rate`` (the
    trials in which some agent deadlocked / some pair collided, int64, and their fractions).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a dcoupling.Scenario, got {type(scenario).__name__}")
    trials = _whole(trials, "trials", 1, 2**31 - 1)
    threads = None if threads is None else _whole(threads, "threads", 1, 4096)
    seed = None if seed is None else _whole(seed, "seed", 0, _SEED_MAX)
    return _core._sweep(scenario, rotations, perturbations, vary, trials, threads, seed)


# ---------------------------------------------------------------------------------------
# Localization: the pipeline of `dcoupling locate`, `calibrate` and `survey`, fed with columns
# instead of files: the ranges and anchors go in as typed columns (the file readers' rules, in
# C++), the records come out as columns; so do the bias, weights and rigid-body tables (the
# survey's anchor ranges still go as CSV text to the file reader).

_RANGE_COLUMNS = ("t", "epoch", "anchor_id", "tag_id", "range", "gt_x", "gt_y", "gt_z")
_TDOA_COLUMNS = ("t", "epoch", "anchor_a", "anchor_b", "tag_id", "tdoa", "gt_x", "gt_y", "gt_z")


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


def _anchor_columns(anchors):
    """Columns anchor_id, x, y[, z]; a (p, n) array gets the ids 0 .. p-1."""
    if isinstance(anchors, _np.ndarray) and anchors.dtype.names or isinstance(anchors, dict):
        return _columns(anchors, "anchors", ("anchor_id", "x", "y", "z"))
    points = _np.asarray(anchors, dtype=_np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f"anchors: expected an array of shape (p, 2) or (p, 3), got shape {points.shape}")
    columns = {"anchor_id": _np.arange(len(points))}
    for k, axis in enumerate("xyz"[: points.shape[1]]):
        columns[axis] = points[:, k]
    return columns


def _extra_range(extra):
    try:
        lo, hi = (float(v) for v in extra)
    except (TypeError, ValueError):
        raise ValueError(f"nlos_extra: expected (min, max) in metres, got {extra!r}") from None
    return lo, hi


def locate(anchors, ranges, height=None, bias=None, dimension=None, refine=False, weights=None,
           epochs=None, time=None, min_flatness=0.05, skip_bad=False, robust=True, robust_threshold=0.5,
           range_sigma=None, track=False, smooth=False, process_noise=0.5, gate=3.0, inject_nlos=None,
           nlos_seed=None, nlos_extra=None, smooth_covariance=None, pattern_min_speed=0.1,
           pattern_below="hold", pattern_jacobian=True, times=None, tdoa=False, rigid_body=None, smooth_lag=None):
    """Locate tags from ranges to known anchors, as ``dcoupling locate`` (same rows, same numbers).

    Single-epoch (default): one position per (epoch, tag) from the anchors that reported in
    that epoch: the all-pairs distance-coupled estimate (eq:distance-coupled_position), robust
    to outliers with n + 2 or more anchors, optionally refined by Gauss-Newton. ``track``: an
    EKF per tag on the ranges (constant velocity, innovation gate); ``smooth``: the same,
    then a Rauch-Tung-Striebel pass per tag. See docs/localization.md.

    Runs without the GIL; Ctrl-C raises ``KeyboardInterrupt`` while the ranges are read
    (every 4096 rows).

    Parameters
    ----------
    anchors : (p, 2) or (p, 3) array (ids 0 .. p-1), or columns ``anchor_id, x, y[, z]``
        Metres (the ``anchors`` columns :func:`survey` returns fit).
    ranges : structured array or dict of columns
        The ranges CSV's columns: ``t, anchor_id, range`` and optionally ``epoch``,
        ``tag_id``, ``gt_x, gt_y[, gt_z]`` (metres, seconds; NaN truth = no truth on that row).
        With ``tdoa``: ``t, anchor_a, anchor_b, tdoa`` (tdoa = d_b - d_a, metres) instead of
        ``anchor_id, range`` (``--tdoa``, docs/localization.md "TDoA").
    height : float, optional
        Known tag height Z: solve x, y in the plane (``--height``).
    bias : columns ``anchor_id, tag_id, bias``, optional
        Per-pair range bias (metres) subtracted first (``--bias``), e.g. what
        :func:`calibrate` returns; its bearing-pattern rows (anchor ids ``@cos1`` ...) are applied
        by the tracker, with the heading from the track's velocity.
    dimension : 2 or 3, optional
        Coordinates to solve (default: the anchors'; 2 with ``height``).
    refine : bool
        Gauss-Newton on the range residuals (``--refine``; not with ``track``/``smooth``).
    weights : columns ``anchor_id, sigma``, optional
        Range standard deviation per anchor for the refinement (``--weights``).
    epochs, time : "FROM:TO" text, optional
        Keep these epochs / first-row times (``--epochs``, ``--time``; ``times=`` is the
        deprecated old spelling of ``time=``).
    min_flatness : float
        Anchor sets flatter than this are degenerate (``--min-flatness``).
    skip_bad : bool
        Skip bad rows (counted, warned) instead of raising ValueError.
    robust : bool
        Robust single-epoch fixes (``--robust on|off``).
    robust_threshold : float
        Metres (``--robust-threshold``); also the tracker's start fix.
    range_sigma : float, optional
        Range standard deviation (m) of the covariance columns and the tracker
        (``--range-sigma``; default 0.09 single-epoch, 0.12 tracking).
    track, smooth : bool
        ``--track`` / ``--smooth`` (smooth implies track).
    smooth_covariance : {"filtered", "rts"}, optional
        Covariance of smoothed fixes (``--smooth-covariance``, only with ``smooth``): the forward
        filter's (default, honest on real ranges) or the smoother's own (right for white range errors).
    process_noise : float
        Tracking: white-acceleration spectral density q, m^2/s^3 (``--process-noise``).
    gate : float
        Tracking: innovation gate in standard deviations, 0 = none (``--gate``).
    inject_nlos : float, optional
        Add seeded NLOS error to this fraction of the ranges (``--inject-nlos``), with
        ``nlos_seed`` (``--nlos-seed``, default 1) and ``nlos_extra = (min, max)`` metres
        (``--nlos-extra``, default (0.5, 3)); both only with ``inject_nlos``.
    pattern_min_speed : float
        Tracking with a bearing pattern in ``bias``: the speed (m/s) above which the heading is
        taken from the track's velocity (``--pattern-min-speed``).
    pattern_below : {"hold", "off"}
        Below that speed: keep the last heading, or apply the per-pair constants only
        (``--pattern-below``).
    pattern_jacobian : bool
        Include the pattern's derivative in the tracker's measurement Jacobian
        (``--pattern-jacobian on|off``).
    smooth_lag : float, optional
        With ``smooth``: a fixed-lag smoother, each fix smoothed with the track this many seconds
        further (``--smooth-lag``); default the whole track.
    rigid_body : columns ``tag_id, x_body, y_body``, optional
        Tracking: the tags' offsets on one platform (metres, body frame): all its tags are
        tracked as one planar pose (``--rigid-body``; needs ``track`` or ``smooth``).

    Returns
    -------
    (positions, summary)
        positions: dict of numpy columns as the command writes them: ``t``, ``epoch``
        (int64), ``tag_id`` (str), ``x``, ``y`` [, ``z``]; with refine ``x_linear`` ...;
        tracking ``vx``, ``vy`` [, ``vz``]; the covariance ``cov_xx, cov_xy, cov_yy``
        (3-D: ``xx, xy, xz, yy, yz, zz``, m^2); ``rejected`` (int64: ranges not used);
        single-epoch robust fixes ``robust`` (str: consistent, rejected, unexplained or
        not_tested) and ``rejected_anchors`` (str: the rejected anchors' ids, ';'-separated); with
        truth ``err`` (and ``err_linear``), NaN where a row has no truth. summary: dict (the
        ``--summary`` JSON; ``ranges`` is "ranges", ``bytes`` 0). Warnings (skipped epochs,
        missing biases) go to ``warnings.warn``.

    Raises
    ------
    ValueError
        A bad value in a column, named with its row: ``ranges['range'][17]: expected a range
        >= 0, got -2`` (``.field``, ``.entries``, ``.expected``, ``.got``), or bad options, named
        by their keyword (``LocateRequest::validate``).
    """
    time = _renamed_window(time, times)
    range_columns = _columns(ranges, "ranges", _TDOA_COLUMNS if tdoa else _RANGE_COLUMNS)
    bias_columns = None if bias is None else _columns(bias, "bias", ("anchor_id", "tag_id", "bias"))
    weight_columns = None if weights is None else _columns(weights, "weights", ("anchor_id", "sigma"))
    body_columns = None if rigid_body is None else _columns(rigid_body, "rigid_body", ("tag_id", "x_body", "y_body"))
    # The option rules are LocateRequest::validate()'s (the command line's too).
    request = _core._LocateRequest()
    request.tdoa, request.bias = bool(tdoa), bias is not None
    request.rigid_body = rigid_body is not None
    request.smooth_lag = None if smooth_lag is None else float(smooth_lag)
    request.height = None if height is None else float(height)
    request.dimension = 0 if dimension is None else _integer(dimension, "dimension")
    request.refine, request.min_flatness = bool(refine), float(min_flatness)
    request.robust, request.robust_threshold = bool(robust), float(robust_threshold)
    request.range_sigma = None if range_sigma is None else float(range_sigma)
    request.track, request.smooth = bool(track), bool(smooth)
    request.smooth_covariance = None if smooth_covariance is None else str(smooth_covariance)
    request.process_noise, request.gate = float(process_noise), float(gate)
    request.inject_nlos = None if inject_nlos is None else float(inject_nlos)
    request.nlos_seed = None if nlos_seed is None else _whole(nlos_seed, "nlos_seed", 0, _SEED_MAX)
    request.nlos_extra = None if nlos_extra is None else _extra_range(nlos_extra)
    request.pattern_min_speed, request.pattern_below = float(pattern_min_speed), str(pattern_below)
    request.pattern_jacobian = bool(pattern_jacobian)
    positions, summary, messages = _core._locate(_anchor_columns(anchors), range_columns, bias_columns, weight_columns, body_columns, request,
                                                 epochs or "", time or "", bool(skip_bad))
    for name in ("robust", "rejected_anchors"):  # single-epoch robust fixes: what was rejected and why
        if name in positions:
            positions[name] = _np.array(positions[name], dtype=str)
    ids, index = positions["tag_id"]
    positions["tag_id"] = _np.array(ids, dtype=object)[index].astype(str) if len(index) else _np.array([], dtype=str)
    for message in messages:
        _warnings.warn(message, stacklevel=2)
    return positions, _json.loads(summary)


def _integer(value, name):
    if isinstance(value, bool) or int(value) != value:
        raise ValueError(f"{name}: expected 2 or 3, got {value!r}")
    return int(value)


def _renamed_window(time, times):
    """``times=`` is the old spelling of ``time=`` (``--time``): still taken, with a warning."""
    if times is None:
        return time
    _warnings.warn("times= is deprecated: use time= (as --time)", DeprecationWarning, stacklevel=3)
    if time is not None:
        raise ValueError("time: expected time= or its old spelling times=, got both")
    return times


def calibrate(anchors, ranges, height=None, dimension=None, epochs=None, time=None, skip_bad=False,
              pattern=None, pattern_harmonics=2, pattern_min_speed=0.1, times=None):
    """Per-pair range biases from ranges with ground truth, as ``dcoupling calibrate`` (same table).

    The bias of each (anchor, tag) is the median of range - true distance over the epochs in
    the window (robust to NLOS ranges); with ``pattern="heading"`` each tag also gets a
    bearing (antenna) pattern fitted to the residuals left by the medians, with the heading
    from the ground-truth path. See docs/localization.md. Runs without the GIL.

    Parameters
    ----------
    anchors : (p, 2) or (p, 3) array (ids 0 .. p-1), or columns ``anchor_id, x, y[, z]``
    ranges : structured array or dict of columns
        As for :func:`locate`, with ground truth ``gt_x, gt_y[, gt_z]``.
    height : float, optional
        Tag height Z when the truth has no ``gt_z`` (``--height``).
    dimension : 2 or 3, optional
        2 without a height: horizontal distances (``--dimension``).
    epochs, time : "FROM:TO" text, optional
        Calibrate on these epochs / first-row times only (``--epochs``, ``--time``); keep
        others for testing (``times=``: the deprecated old spelling of ``time=``).
    skip_bad : bool
        Skip bad rows (counted, warned) instead of raising ValueError.
    pattern : None or "heading"
        Also fit each tag's bearing pattern (``--pattern heading``).
    pattern_harmonics : 2 or (1, 2)
        The second harmonic only (default), or both (``--pattern-harmonics 1,2``).
    pattern_min_speed : float
        Only fixes moving faster than this (m/s) give the pattern samples.

    Returns
    -------
    (bias, summary)
        bias: dict of numpy columns ``anchor_id`` (str), ``tag_id`` (str), ``bias`` (m),
        ``n`` (int64 samples), ``mad`` (m; NaN on pattern rows), the rows the command writes,
        ready for ``locate(bias=...)``. summary: dict with ``pairs``, ``rows_read``,
        ``rows_used``, ``rows_without_truth``, ``bad_rows``, ``epochs``,
        ``epochs_outside_window``, ``truth_model``, ``patterns`` (per tag: ``tag_id``,
        ``samples``, ``rms_before``, ``rms_after``) and ``pattern_skipped`` (tag ids).
    """
    if pattern not in (None, "heading"):
        raise ValueError(f"pattern: expected None or 'heading', got {pattern!r}")
    time = _renamed_window(time, times)
    # The rules are CalibrateRequest.validate()'s, as for the command line.
    request = _core._CalibrateRequest()
    request.height = None if height is None else float(height)
    request.dimension = 0 if dimension is None else int(dimension)
    request.pattern = pattern == "heading"
    request.pattern_harmonics = [int(h) for h in pattern_harmonics] if isinstance(pattern_harmonics, (tuple, list)) \
        else [int(pattern_harmonics)]
    request.pattern_min_speed = float(pattern_min_speed)
    bias, summary, messages = _core._calibrate(_anchor_columns(anchors), _columns(ranges, "ranges", _RANGE_COLUMNS),
                                               request, epochs or "", time or "", bool(skip_bad))
    for message in messages:
        _warnings.warn(message, stacklevel=2)
    for key in ("anchor_id", "tag_id"):
        bias[key] = _np.array(bias[key], dtype=str)
    return bias, _json.loads(summary)


def survey(ranges, dimension=2, anchor_height=None, tag_height=None, prior=None, anchor_ranges=None,
           loss="huber", loss_scale=0.1, epochs=None, time=None, skip_bad=False, times=None, solver="schur"):
    """Anchor positions (and the tag path) from ranges alone, as ``dcoupling survey``.

    Robust nonlinear least squares over every anchor and every tag position (one
    per (epoch, tag)); see docs/localization.md. Same problem, same solve, same numbers as
    the command line (the anchors to the last bit, the summary's statistics equal).
    Runs without the GIL; Ctrl-C raises ``KeyboardInterrupt`` (the solver is stopped at
    its next iteration).

    Parameters
    ----------
    ranges : structured array or dict of columns
        The ranges CSV's columns ``t, anchor_id, range`` and optionally ``epoch``,
        ``tag_id`` (metres, seconds; ground-truth columns are ignored).
    dimension : 2 or 3
        2: anchors and tags in horizontal planes (``--dimension``); 3: free.
    anchor_height, tag_height : float, optional
        Planar: the anchors' height ZA (written as the anchors' ``z``) and the tags' ZT
        (default ZA), metres (``--anchor-height``, ``--tag-height``).
    prior : (p, n) array (ids 0 .. p-1) or columns ``anchor_id, x, y[, z]``, optional
        Approximate anchors: seed the solve; the result is in their frame (``--prior``).
    anchor_ranges : columns ``anchor_a, anchor_b, range``, optional
        Measured anchor-to-anchor ranges (``--anchor-ranges``).
    loss : "huber" or "cauchy"; loss_scale : float, metres
        The robust loss (``--loss``, ``--loss-scale``).
    solver : "schur" or "ceres"
        ``--solver``: the survey's own Levenberg-Marquardt with the positions eliminated one at a
        time (default) or Ceres Solver's (the same anchors to about 1e-8 m, ten times the memory;
        only in a build with Ceres: ``"ceres" in dcoupling.SURVEY_SOLVERS``).
    epochs, time : "FROM:TO" text, optional
        Only these epochs / times (``--epochs``, ``--time``; ``times=`` is deprecated).
    skip_bad : bool
        Skip bad rows (warned, counted) instead of raising ValueError.

    Returns
    -------
    (anchors, path, summary)
        anchors: dict of numpy columns, those of the anchors CSV the command writes
        (``anchor_id`` (str), ``x``, ``y`` [, ``z``]) plus ``std_x``, ``std_y`` [, ``std_z``]
        (per-anchor standard deviations, metres; 0 for the gauge's fixed coordinates).
        path: the tag positions, dict of ``t`` (the first row's time), ``epoch`` (int64),
        ``tag_id`` (str), ``x``, ``y`` [, ``z``] (NaN where a position had too few ranges;
        planar ``z`` = ZT when heights are given). summary: the ``--summary`` JSON as a dict
        (``residual_rms``, ``residual_rms_inliers``, ``ranges_rejected``, ``iterations``,
        ``converged``, ``anchor_estimates`` ...; ``ranges`` is "ranges", a prior "prior").

    Raises
    ------
    ValueError
        A bad value in a column, named with its row (``ranges['range'][5]: expected a range >= 0,
        got -1``; ``.field``, ``.entries``, ``.expected``, ``.got``). Bad options or data the survey cannot use (an anchor seen from too few positions or
        from a collinear path), with the command line's message; ``solver="ceres"`` in a
        build without Ceres.
    """
    time = _renamed_window(time, times)
    range_columns = _columns(ranges, "ranges", _RANGE_COLUMNS[:5])
    prior_columns = None if prior is None else _anchor_columns(prior)
    pair_columns = None if anchor_ranges is None else _columns(anchor_ranges, "anchor_ranges",
                                                               ("anchor_a", "anchor_b", "range"))
    out = _core._survey(
        range_columns, prior_columns, pair_columns, int(dimension), None if anchor_height is None else float(anchor_height),
        None if tag_height is None else float(tag_height), str(loss), float(loss_scale), str(solver), epochs or "",
        time or "", bool(skip_bad))
    for message in out["warnings"]:
        _warnings.warn(message, stacklevel=2)
    axes = "xyz"[:dimension]
    planar_z = dimension == 2 and anchor_height is not None
    anchors = {"anchor_id": _np.array(out["anchor_ids"], dtype=str)}
    for k, axis in enumerate(axes):
        anchors[axis] = out["anchors"][:, k].copy()
    if planar_z:
        anchors["z"] = _np.full(len(out["anchor_ids"]), float(anchor_height))
    for k, axis in enumerate(axes):
        anchors["std_" + axis] = out["anchor_std"][:, k].copy()
    path = {"t": out["position_t"], "epoch": out["position_epoch"],
            "tag_id": _np.array(out["position_tag"], dtype=str)}
    for k, axis in enumerate(axes):
        path[axis] = out["positions"][:, k].copy()
    if planar_z:
        path["z"] = _np.full(len(path["t"]), float(anchor_height if tag_height is None else tag_height))
    return anchors, path, _json.loads(out["summary"])
