"""Recorded and generated IMU traces: one :class:`Trace` type and its loaders.

Formats (``docs/TRACES.md``): BROAD ``.hdf5`` (also ``.h5``) and ``.mat`` trials, and a plain
CSV format. Units: time s, gyroscope rad/s, accelerometer m/s² (specific force), magnetometer
any unit (BROAD: µT). Ground truth, when present, is a quaternion ``[w, x, y, z]`` rotating
sensor vectors into ENU; rows of NaN mark samples without ground truth.

Every problem with a file raises :class:`~dipahrs.errors.TraceError` with a message that starts
with the file name and says what is wrong (missing key or column, wrong shape, non-finite
sensor rows, non-increasing time, unknown format, empty or corrupt file, non-unit ground truth).

Public API: :class:`Trace`, :func:`load`, :func:`load_many`, :func:`save_csv`,
:func:`validate`, :func:`broad_trials`, :func:`trace_files`, :func:`trial_number`,
:func:`trial_group`, :func:`by_group`, :data:`BROAD_GROUPS`.
"""
from __future__ import annotations

import io
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Union

import numpy as np

from .errors import TraceError

PathLike = Union[str, "os.PathLike[str]"]


def time_steps(t: np.ndarray, rate: float) -> np.ndarray:
    """Per-sample time steps (s) of the time stamps ``t``: the differences, the first sample
    the nominal 1/``rate``."""
    d = np.empty_like(t)
    d[0] = 1.0 / rate
    d[1:] = np.diff(t)
    return d


@dataclass
class Trace:
    """One IMU recording (or generated trace), all arrays of the same length ``N``."""

    name: str
    t: np.ndarray            # (N,) s, strictly increasing
    gyr: np.ndarray          # (N, 3) rad/s, sensor frame
    acc: np.ndarray          # (N, 3) m/s², specific force, sensor frame
    mag: np.ndarray          # (N, 3) magnetic field (BROAD: µT), sensor frame
    rate: float              # Hz (nominal sampling rate)
    quat: Optional[np.ndarray] = None      # (N, 4) ground truth w x y z, sensor → ENU; NaN rows = missing
    movement: Optional[np.ndarray] = None  # (N,) bool: samples that count in the metrics
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> np.ndarray:
        """Per-sample time step (s); the first sample uses the nominal 1/rate."""
        return time_steps(self.t, self.rate)

    def slice(self, start: int, stop: int) -> "Trace":
        """A sub-trace of samples ``start:stop`` (time keeps its origin)."""
        s = np.s_[start:stop]
        return Trace(
            name=self.name, t=self.t[s], gyr=self.gyr[s], acc=self.acc[s], mag=self.mag[s],
            rate=self.rate,
            quat=None if self.quat is None else self.quat[s],
            movement=None if self.movement is None else self.movement[s],
            source=self.source, meta=dict(self.meta),
        )


# --------------------------------------------------------------------------------------------
# Constants

BROAD_KEYS = ("imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement")
BROAD_WIDTH = {"imu_gyr": 3, "imu_acc": 3, "imu_mag": 3, "opt_quat": 4}

#: File suffix → format. Anything else is an unknown format.
FORMATS = {".hdf5": "hdf5", ".h5": "hdf5", ".mat": "mat", ".csv": "csv"}

#: Ground-truth quaternions must have | |q| - 1 | <= this (rows of NaN are allowed).
QUAT_NORM_TOL = 1e-3

CSV_TIME = "t"
CSV_SENSORS = ("gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz")
CSV_REQUIRED = (CSV_TIME,) + CSV_SENSORS
CSV_QUAT = ("qw", "qx", "qy", "qz")
CSV_MOVEMENT = "movement"
CSV_MAGIC = "# dipahrs trace v1 (format: docs/TRACES.md)"

#: BROAD trial numbers of the project's headline groups (see :func:`trial_group`).
BROAD_GROUPS: Dict[str, tuple] = {
    "undisturbed": tuple(range(1, 24)),
    "tapping_vibration": (24, 25, 26, 27),
    "magnetic": (28, 30, 32, 34, 36),
    "disturbed_other": (29, 31, 33, 35, 37, 38, 39),
}
_GROUP_OF = {n: g for g, ns in BROAD_GROUPS.items() for n in ns}

# How many offending indices an error message lists before "…".
_SHOW = 5


# --------------------------------------------------------------------------------------------
# BROAD trial names and groups

def trial_number(name) -> Optional[int]:
    """BROAD trial number (1–39) from a trial name, file name or path; ``None`` if not BROAD."""
    base = Path(str(name)).name
    m = re.match(r"(\d\d)_", base)
    if not m:
        return None
    n = int(m.group(1))
    return n if 1 <= n <= 39 else None


def trial_group(name) -> Optional[str]:
    """The project's BROAD group of a trial: ``'undisturbed'`` (01–23), ``'tapping_vibration'``
    (24–27), ``'magnetic'`` (28, 30, 32, 34, 36) or ``'disturbed_other'`` (29, 31, 33, 35,
    37–39). ``None`` for a name that is not a BROAD trial (e.g. a generated trace)."""
    n = trial_number(name)
    return None if n is None else _GROUP_OF[n]


def by_group(names: Iterable) -> Dict[str, list]:
    """Group items (names, paths or :class:`Trace` objects) by :func:`trial_group`.

    Items that are not BROAD trials go under ``'other'``. Groups keep the input order.
    """
    out: Dict[str, list] = {}
    for item in names:
        key = item.name if isinstance(item, Trace) else item
        out.setdefault(trial_group(key) or "other", []).append(item)
    return out


def _one_per_stem(directory: PathLike, order: Sequence[str]) -> List[Path]:
    d = Path(directory)
    if not d.exists():
        raise TraceError(f"{d}: no such folder")
    if not d.is_dir():
        raise TraceError(f"{d}: not a folder")
    best: Dict[str, Path] = {}
    for p in d.iterdir():
        suffix = p.suffix.lower()
        if suffix not in order or not p.is_file():
            continue
        cur = best.get(p.stem)
        if cur is None or order.index(suffix) < order.index(cur.suffix.lower()):
            best[p.stem] = p
    return [best[s] for s in sorted(best)]


def broad_trials(directory: PathLike) -> List[Path]:
    """BROAD trial files in ``directory``: ``*.hdf5`` and ``*.mat``, one per stem (hdf5
    preferred), sorted by name. An empty list if there are none."""
    return _one_per_stem(directory, (".hdf5", ".mat"))


def csv_has_trace_header(path: PathLike) -> bool:
    """Whether a CSV file's header row (the first line that is neither blank nor a ``#``
    comment) names every required trace column; a cheap look at the first lines only."""
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as f:
            for _, line in zip(range(1000), f):
                s = line.strip()
                if not s or s.startswith("#"):
                    continue
                header = {c.strip().strip('"').strip("'").strip().lower() for c in s.split(",")}
                return all(c in header for c in CSV_REQUIRED)
    except OSError:
        return True     # let load() report the problem
    return False


def trace_files(directory: PathLike, skipped: Optional[List[Path]] = None) -> List[Path]:
    """All loadable trace files in ``directory``, one per stem (hdf5 > h5 > mat > csv).

    CSV files whose header is not a trace header (e.g. BROAD's ``published_tagp_rmse.csv``)
    are left out, and appended to ``skipped`` when a list is given."""
    found = _one_per_stem(directory, (".hdf5", ".h5", ".mat", ".csv"))
    keep = []
    for p in found:
        if p.suffix.lower() == ".csv" and not csv_has_trace_header(p):
            if skipped is not None:
                skipped.append(p)
            continue
        keep.append(p)
    return keep


def expand_paths(items: Sequence[PathLike]) -> List[Path]:
    """Command-line trace arguments → files: a folder stands for its :func:`trace_files`
    (an error if it has none; CSVs that are not traces are named on stderr and skipped),
    anything else is taken as a file (``load`` checks it)."""
    paths: List[Path] = []
    for p in items:
        pp = Path(p)
        if pp.is_dir():
            skipped: List[Path] = []
            found = trace_files(pp, skipped)
            for q in skipped:
                print(f"dipahrs: skipping {q}: not a trace (its header lacks {','.join(CSV_REQUIRED)})",
                      file=sys.stderr)
            if not found:
                raise TraceError(f"{pp}: no trace files in this folder ({', '.join(sorted(FORMATS))})")
            paths.extend(found)
        else:
            paths.append(pp)
    return paths


# --------------------------------------------------------------------------------------------
# Validation shared by every format

def _list_indices(idx: np.ndarray, describe: Callable[[int], str]) -> str:
    shown = ", ".join(describe(int(i)) for i in idx[:_SHOW])
    more = f", … ({len(idx) - _SHOW} more)" if len(idx) > _SHOW else ""
    return shown + more


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _sample(i: int) -> str:
    return str(i)


def _check_finite(where: str, name: str, a: np.ndarray, describe: Callable[[int], str],
                  what: str = "sample") -> None:
    bad = ~np.isfinite(a)
    if bad.ndim > 1:
        bad = bad.any(axis=tuple(range(1, bad.ndim)))
    if bad.any():
        idx = np.flatnonzero(bad)
        raise TraceError(
            f"{where}: non-finite values (NaN/inf/empty) in {name} at {_plural(len(idx), what)}: "
            f"{_list_indices(idx, describe)}")


def _check_time(where: str, t: np.ndarray, describe: Callable[[int], str]) -> None:
    if t.shape[0] < 2:
        return
    d = np.diff(t)
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise TraceError(
            f"{where}: time is not strictly increasing at {_plural(bad.size, 'sample')}, first at "
            f"{describe(i)} (t = {float(t[i - 1])!r} then {float(t[i])!r} s)")


def _check_quat(where: str, name: str, q: np.ndarray, describe: Callable[[int], str]) -> None:
    nan_any = np.isnan(q).any(axis=1)
    nan_all = np.isnan(q).all(axis=1)
    partial = np.flatnonzero(nan_any & ~nan_all)
    if partial.size:
        raise TraceError(
            f"{where}: ground truth {name} is missing some but not all components at "
            f"{_plural(partial.size, 'sample')}: {_list_indices(partial, describe)} "
            "(a row is either four numbers or all NaN/empty)")
    inf = np.flatnonzero(np.isinf(q).any(axis=1))
    if inf.size:
        raise TraceError(f"{where}: ground truth {name} is infinite at "
                         f"{_plural(inf.size, 'sample')}: {_list_indices(inf, describe)}")
    with np.errstate(invalid="ignore"):
        norm = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = np.flatnonzero(np.abs(norm - 1.0) > QUAT_NORM_TOL)  # NaN rows compare False
    if bad.size:
        i = int(bad[0])
        raise TraceError(
            f"{where}: ground truth {name} is not a unit quaternion at "
            f"{_plural(bad.size, 'sample')} (|q| must be within {QUAT_NORM_TOL:g} of 1; first "
            f"|q| = {norm[i]:.6g}): {_list_indices(bad, describe)}")


def _check_movement(where: str, name: str, m: np.ndarray, describe: Callable[[int], str]) -> np.ndarray:
    if m.dtype == bool:
        return m
    if not (np.issubdtype(m.dtype, np.number)):
        raise TraceError(f"{where}: {name} must be 0/1 or bool, not {m.dtype}")
    with np.errstate(invalid="ignore"):
        bad = np.flatnonzero(~((m == 0) | (m == 1)))
    if bad.size:
        raise TraceError(f"{where}: {name} must be 0 or 1, found other values at "
                         f"{_plural(bad.size, 'sample')}: {_list_indices(bad, describe)}")
    return m.astype(bool)


def _check_rate(where: str, rate) -> float:
    try:
        r = float(rate)
    except (TypeError, ValueError):
        raise TraceError(f"{where}: sampling rate {rate!r} is not a number") from None
    if not np.isfinite(r) or r <= 0:
        raise TraceError(f"{where}: sampling rate must be a positive number of Hz, got {r!r}")
    return r


def _check_shape(where: str, name: str, a: np.ndarray, n: Optional[int], width: int) -> None:
    expect = f"(N, {width})" if n is None else f"({n}, {width})"
    if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
        raise TraceError(f"{where}: {name} has shape {tuple(a.shape)}, expected {expect}")


def validate(trace: Trace, where: Optional[str] = None) -> None:
    """Check a :class:`Trace` built in code the way the loaders check files.

    Raises :class:`TraceError` naming ``where`` (default: the trace's source or name).
    """
    where = where or trace.source or trace.name or "trace"
    t = np.asarray(trace.t)
    if t.ndim != 1 or t.shape[0] == 0:
        raise TraceError(f"{where}: t has shape {tuple(t.shape)}, expected (N,) with N ≥ 1")
    n = t.shape[0]
    _check_rate(where, trace.rate)
    _check_finite(where, "t", t, _sample)
    for name in ("gyr", "acc", "mag"):
        a = np.asarray(getattr(trace, name))
        _check_shape(where, name, a, n, 3)
        _check_finite(where, name, a, _sample)
    _check_time(where, t, _sample)
    if trace.quat is not None:
        q = np.asarray(trace.quat, dtype=float)
        _check_shape(where, "quat", q, n, 4)
        _check_quat(where, "quat", q, _sample)
    if trace.movement is not None:
        m = np.asarray(trace.movement)
        if m.shape != (n,):
            raise TraceError(f"{where}: movement has shape {tuple(m.shape)}, expected ({n},)")
        _check_movement(where, "movement", m, _sample)


# --------------------------------------------------------------------------------------------
# BROAD hdf5 / mat

def _as_numeric(where: str, key: str, a) -> np.ndarray:
    a = np.asarray(a)
    if not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        raise TraceError(f"{where}: {key} holds {a.dtype} data, expected numbers")
    return a


def _read_hdf5(path: Path) -> dict:
    import h5py
    try:
        f = h5py.File(path, "r")
    except Exception as e:  # noqa: BLE001 - h5py raises OSError and others for bad files
        raise TraceError(f"{path}: not a readable HDF5 file ({e})") from None
    try:
        with f:
            missing = [k for k in BROAD_KEYS if k not in f]
            if "sampling_rate" not in f.attrs and "sampling_rate" not in f:
                missing.append("sampling_rate (attribute)")
            if missing:
                raise TraceError(f"{path}: missing BROAD key(s): {', '.join(missing)}")
            d = {}
            for k in BROAD_KEYS:
                obj = f[k]
                if not isinstance(obj, h5py.Dataset):
                    raise TraceError(f"{path}: {k} is a {type(obj).__name__}, expected a dataset")
                d[k] = obj[()]
            rate = f.attrs["sampling_rate"] if "sampling_rate" in f.attrs else f["sampling_rate"][()]
            d["sampling_rate"] = np.asarray(rate)
            info = f.attrs.get("info")
            if isinstance(info, bytes):
                info = info.decode("utf-8", "replace")
            d["info"] = str(info) if info is not None else ""
    except TraceError:
        raise
    except Exception as e:  # noqa: BLE001 - corrupt datasets surface as various errors
        raise TraceError(f"{path}: cannot read HDF5 data ({type(e).__name__}: {e})") from None
    return d


def _read_mat(path: Path) -> dict:
    import scipy.io as spio
    try:
        m = spio.loadmat(str(path), variable_names=list(BROAD_KEYS) + ["sampling_rate", "info"])
    except NotImplementedError as e:  # MATLAB v7.3 files are HDF5 inside
        raise TraceError(f"{path}: MATLAB v7.3 files are not supported ({e}); save with "
                         "`save(..., '-v7')` or use the .hdf5 version of the trial") from None
    except Exception as e:  # noqa: BLE001 - scipy raises ValueError, MatReadError, OSError, ...
        raise TraceError(f"{path}: not a readable MATLAB .mat file ({type(e).__name__}: {e})") from None
    missing = [k for k in BROAD_KEYS + ("sampling_rate",) if k not in m]
    if missing:
        raise TraceError(f"{path}: missing BROAD key(s): {', '.join(missing)}")
    d = {k: m[k] for k in BROAD_KEYS + ("sampling_rate",)}
    info = m.get("info")
    d["info"] = str(np.asarray(info).ravel()[0]) if info is not None and np.asarray(info).size else ""
    return d


def _broad_trace(path: Path, d: dict, fmt: str) -> Trace:
    where = str(path)
    arrays = {k: _as_numeric(where, k, d[k]) for k in BROAD_KEYS}
    rate_a = _as_numeric(where, "sampling_rate", d["sampling_rate"])
    if rate_a.size != 1:
        raise TraceError(f"{where}: sampling_rate has shape {tuple(rate_a.shape)}, expected one number")
    rate = _check_rate(where, rate_a.item())

    gyr = arrays["imu_gyr"]
    if gyr.ndim != 2 or gyr.shape[1] != 3:
        raise TraceError(f"{where}: imu_gyr has shape {tuple(gyr.shape)}, expected (N, 3)")
    n = gyr.shape[0]
    if n == 0:
        raise TraceError(f"{where}: no samples (imu_gyr has shape {tuple(gyr.shape)})")
    for k, w in BROAD_WIDTH.items():
        _check_shape(where, k, arrays[k], n, w)
    mv = arrays["movement"]
    if mv.shape not in ((n,), (n, 1), (1, n)):
        raise TraceError(f"{where}: movement has shape {tuple(mv.shape)}, expected ({n},) or ({n}, 1)")
    mv = _check_movement(where, "movement", mv.reshape(n), _sample)

    gyr, acc, mag, quat = (np.asarray(arrays[k], dtype=np.float64)
                           for k in ("imu_gyr", "imu_acc", "imu_mag", "opt_quat"))
    for k, a in (("imu_gyr", gyr), ("imu_acc", acc), ("imu_mag", mag)):
        _check_finite(where, k, a, _sample)
    _check_quat(where, "opt_quat", quat, _sample)
    meta = {"format": fmt, "group": trial_group(path.stem), "dataset": "broad"}
    if d.get("info"):
        meta["info"] = d["info"]
    return Trace(name=path.stem, t=np.arange(n, dtype=np.float64) / rate, gyr=gyr, acc=acc,
                 mag=mag, rate=rate, quat=quat, movement=mv, source=str(path), meta=meta)


# --------------------------------------------------------------------------------------------
# CSV

def _parse_rows_slow(path: Path, columns: List[str], rows: List[str], lines: List[int]) -> np.ndarray:
    """Field-by-field parse that names the first bad line/column (used when the fast path fails)."""
    out = np.empty((len(rows), len(columns)))
    for r, (text, ln) in enumerate(zip(rows, lines)):
        fields = text.split(",")
        if len(fields) != len(columns):
            raise TraceError(f"{path}: line {ln} has {len(fields)} fields, the header has "
                             f"{len(columns)} ({','.join(columns)})")
        for c, s in enumerate(fields):
            s = s.strip()
            if not s:
                out[r, c] = np.nan
                continue
            try:
                out[r, c] = float(s)
            except ValueError:
                raise TraceError(f"{path}: line {ln}, column {columns[c]!r}: {s!r} is not a number") from None
    return out


def _read_csv(path: Path) -> Trace:
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise TraceError(f"{path}: cannot read ({e.strerror or e})") from None
    if not raw.strip():
        raise TraceError(f"{path}: empty file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise TraceError(f"{path}: not a UTF-8 text CSV file (undecodable byte at offset {e.start})") from None
    if "\x00" in text:
        raise TraceError(f"{path}: not a text CSV file (contains NUL bytes)")

    meta: Dict[str, str] = {}
    meta_line: Dict[str, int] = {}
    header: Optional[List[str]] = None
    header_line = 0
    rows: List[str] = []
    lines: List[int] = []
    for ln, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            if "=" in body:
                k, v = body.split("=", 1)
                k = k.strip()
                if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", k):
                    meta[k] = v.strip()
                    meta_line[k] = ln
            continue
        if header is None:
            header = [c.strip().strip('"').strip("'").strip().lower() for c in s.split(",")]
            header_line = ln
            continue
        rows.append(s)
        lines.append(ln)
    if header is None:
        raise TraceError(f"{path}: no header row (expected columns {','.join(CSV_REQUIRED)})")

    seen = set()
    dup = sorted({c for c in header if c in seen or seen.add(c)})
    if dup:
        raise TraceError(f"{path}: line {header_line}: duplicate column(s) {', '.join(dup)}")
    missing = [c for c in CSV_REQUIRED if c not in header]
    if missing:
        raise TraceError(f"{path}: missing column(s) {', '.join(missing)} in the header on line "
                         f"{header_line} (required: {','.join(CSV_REQUIRED)})")
    q_have = [c for c in CSV_QUAT if c in header]
    if q_have and len(q_have) != 4:
        raise TraceError(f"{path}: ground-truth columns must be all of {','.join(CSV_QUAT)} or "
                         f"none; missing {', '.join(c for c in CSV_QUAT if c not in header)}")
    if not rows:
        raise TraceError(f"{path}: no data rows after the header (line {header_line})")

    # Fast path: NumPy's C parser, with empty fields spelled "nan" (plain str.replace, fast).
    body = "\n" + "\n".join(rows) + "\n"
    if ",," in body or "\n," in body or ",\n" in body:
        body = body.replace("\n,", "\nnan,").replace(",\n", ",nan\n")
        body = body.replace(",,", ",nan,").replace(",,", ",nan,")  # twice: ",,," needs it
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", dtype=np.float64, comments=None, ndmin=2)
        if data.shape[1] != len(header):
            raise ValueError("column count")
    except ValueError:
        data = _parse_rows_slow(path, header, rows, lines)

    line_of = np.asarray(lines)

    def describe(i: int) -> str:
        return f"{i} (line {int(line_of[i])})"

    col = {c: data[:, j] for j, c in enumerate(header)}
    where = str(path)
    t = np.ascontiguousarray(col[CSV_TIME])
    _check_finite(where, "column t", t, describe, what="row")
    sens = np.column_stack([col[c] for c in CSV_SENSORS])
    bad = ~np.isfinite(sens)
    if bad.any():
        idx = np.flatnonzero(bad.any(axis=1))
        cols = sorted({CSV_SENSORS[j] for j in np.flatnonzero(bad.any(axis=0))}, key=CSV_SENSORS.index)
        raise TraceError(
            f"{where}: non-finite values (NaN/inf/empty) in sensor column(s) {', '.join(cols)} at "
            f"{_plural(len(idx), 'row')}: {_list_indices(idx, describe)}")
    _check_time(where, t, describe)

    quat = None
    if q_have:
        quat = np.column_stack([col[c] for c in CSV_QUAT])
        _check_quat(where, "(qw,qx,qy,qz)", quat, describe)
    movement = None
    if CSV_MOVEMENT in col:
        movement = _check_movement(where, "column movement", col[CSV_MOVEMENT], describe)

    if "rate_hz" in meta:
        rate = _check_rate(f"{where}: line {meta_line['rate_hz']}: rate_hz", meta["rate_hz"])
    elif t.shape[0] >= 2:
        rate = _check_rate(where, 1.0 / float(np.median(np.diff(t))))
    else:
        raise TraceError(f"{where}: one sample and no '# rate_hz=…' comment: cannot tell the rate")

    name = meta.pop("name", "") or path.stem
    meta.pop("rate_hz", None)
    meta["format"] = "csv"
    meta["group"] = trial_group(name)
    ignored = [c for c in header if c not in CSV_REQUIRED + CSV_QUAT + (CSV_MOVEMENT,)]
    if ignored:
        meta["ignored_columns"] = ignored
    return Trace(name=name, t=t, gyr=np.ascontiguousarray(sens[:, 0:3]),
                 acc=np.ascontiguousarray(sens[:, 3:6]), mag=np.ascontiguousarray(sens[:, 6:9]),
                 rate=rate, quat=quat, movement=movement, source=where, meta=meta)


def _has_line_break(s: str) -> bool:
    return len(("x" + s + "x").splitlines()) > 1  # \n, \r and the Unicode line breaks


def _fmt_col(a: np.ndarray, nan_empty: bool = False) -> List[str]:
    vals = a.tolist()  # Python floats: repr() is the shortest exact round-trip form
    if nan_empty:
        return ["" if v != v else repr(v) for v in vals]
    return [repr(v) for v in vals]


def save_csv(trace: Trace, path: PathLike) -> Path:
    """Write ``trace`` as CSV (``docs/TRACES.md``); :func:`load` gives back the same arrays
    bit for bit (floats in shortest round-trip form), the same rate and name.

    Missing ground truth (NaN rows) is written as empty cells. ``meta`` entries whose value is a
    one-line string are kept as ``# key=value`` comments. The file is written to a temporary
    name and renamed, so a failed write never leaves half a file.
    """
    path = Path(path)
    validate(trace, where=f"{path} (trace {trace.name!r})")
    if _has_line_break(trace.name):
        raise TraceError(f"{path}: trace name {trace.name!r} contains a line break")
    head = [CSV_MAGIC, f"# name={trace.name}", f"# rate_hz={float(trace.rate)!r}"]
    for k, v in trace.meta.items():
        if (k in ("name", "rate_hz", "format", "group") or not isinstance(v, str)
                or _has_line_break(v) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", k)):
            continue
        head.append(f"# {k}={v}")
    columns = list(CSV_REQUIRED)
    cols = [_fmt_col(np.asarray(trace.t, dtype=float))]
    for a in (trace.gyr, trace.acc, trace.mag):
        a = np.asarray(a, dtype=float)
        cols += [_fmt_col(a[:, j]) for j in range(3)]
    if trace.quat is not None:
        q = np.asarray(trace.quat, dtype=float)
        columns += list(CSV_QUAT)
        cols += [_fmt_col(q[:, j], nan_empty=True) for j in range(4)]
    if trace.movement is not None:
        columns.append(CSV_MOVEMENT)
        cols.append(["1" if v else "0" for v in np.asarray(trace.movement).astype(bool).tolist()])
    body = "\n".join(map(",".join, zip(*cols)))
    text = "\n".join(head) + "\n" + ",".join(columns) + "\n" + body + "\n"

    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise TraceError(f"{path}: cannot write: folder {directory} does not exist")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        raise TraceError(f"{path}: cannot write ({e.strerror or e})") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


# --------------------------------------------------------------------------------------------
# Entry points

def load(path: PathLike) -> Trace:
    """Load a trace from a BROAD ``.hdf5``/``.h5``/``.mat`` trial or a CSV file.

    The format follows the file's suffix (case-insensitive). Raises :class:`TraceError`, naming
    the file and the problem, for anything that is not a valid trace.
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if not path.exists():
        raise TraceError(f"{path}: no such file")
    if path.is_dir():
        raise TraceError(f"{path}: is a folder, not a trace file")
    if fmt is None:
        raise TraceError(f"{path}: unknown trace format {path.suffix or '(no suffix)'!r}; "
                         f"expected one of {', '.join(sorted(FORMATS))}")
    if fmt == "csv":
        return _read_csv(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise TraceError(f"{path}: cannot read ({e.strerror or e})") from None
    if size == 0:
        raise TraceError(f"{path}: empty file")
    if not os.access(path, os.R_OK):
        raise TraceError(f"{path}: cannot read (permission denied)")
    d = _read_hdf5(path) if fmt == "hdf5" else _read_mat(path)
    return _broad_trace(path, d, fmt)


def load_many(paths: Union[PathLike, Iterable[PathLike]], *, show_progress: Optional[bool] = None) -> List[Trace]:
    """Load several traces, in order. A folder stands for its :func:`trace_files`.

    ``show_progress``: ``None`` = automatic (stderr TTY), see :mod:`dipahrs.progress`.
    The first bad file raises its :class:`TraceError`.
    """
    from .progress import progress

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    files = expand_paths(list(paths))
    return [load(p) for p in progress(files, desc="loading traces", enabled=show_progress)]
