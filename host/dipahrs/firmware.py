"""The fixed-point C core (``firmware/core``) through cffi, and the bridge to the float reference.

Build: the *same* C sources as the MCU build are compiled for the host with
``-std=c99 -Wall -Wextra -Werror -pedantic`` into objects (cffi's own wrapper does not take
``-pedantic``, so the core objects are built here and linked into the cffi module). Two
variants: ``release`` (-O2) and ``ubsan`` (``-fsanitize=undefined -fno-sanitize-recover=all``:
any undefined behaviour aborts the process). Modules are built on demand into ``build/cffi/``
under a name that carries a hash of every source, header, flag and the compiler version, so a
changed source rebuilds and concurrent test processes never see half-written files (a file
lock serialises builds; the finished module is renamed into place).

Python API::

    core = Core(settings, method="proposed", profile="shimmer2r")   # or calibration=...
    s = core.update(gyr_counts, acc_counts, mag_counts, dt_us)      # one sample -> Sample
    out = core.run_counts(gyr, acc, mag, dt_us)                    # one C call -> Output

    out = run(trace_or_raw, settings, method)   # like dipahrs.reference.run, on the node's counts

Settings are converted from :class:`dipahrs.reference.Settings` in one place
(:func:`dipahrs.fixedpoint.c_settings`); C errors become :class:`CoreError` /
:class:`CoreSettingsError` naming the field.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import math
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from . import fixedpoint as fx
from .errors import DipahrsError, SettingsError, TraceError
from .reference import METHODS, Output, Sample, Settings

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "firmware" / "core"
SRC = CORE / "src"
INCLUDE = CORE / "include"
BUILD = Path(os.environ.get("DIPAHRS_BUILD", ROOT / "build")) / "cffi"

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC"]
# The host build holds every particle count PARAMS allows; results do not depend on the capacity.
CAPACITY = ["-DDIPAHRS_MAX_PARTICLES=64"]
VARIANTS = {
    "release": {"cflags": ["-O2"], "ldflags": []},
    "ubsan": {"cflags": ["-O1", "-g", "-fsanitize=undefined", "-fno-sanitize-recover=all",
                         "-fno-omit-frame-pointer"], "ldflags": ["-fsanitize=undefined"]},
}
MAX_PARTICLES = 64   # DIPAHRS_MAX_PARTICLES of the host build (the MCU default is 32)

CDEF = """
typedef int... dipahrs_result_t;
typedef int... dipahrs_field_t;
typedef int... dipahrs_sensor_t;
typedef struct { %SETTINGS_FIELDS% ...; } dipahrs_settings_t;
typedef struct {
    int16_t offset_counts[3];
    int32_t sensitivity_q16[3];
    int16_t alignment_q14[9];
} dipahrs_calibration_t;
typedef struct { int16_t gyr[3]; int16_t acc[3]; int16_t mag[3]; } dipahrs_raw_t;
typedef struct { int32_t w, x, y, z; } dipahrs_quaternion_t;
typedef struct {
    int32_t q[4]; int32_t k_q30; int32_t norm_dev_q16; int32_t dip_dev_ba; int32_t dpsi_ba;
    uint8_t flags; uint8_t fired;
} dipahrs_output_t;
typedef struct { ...; } dipahrs_state_t;
extern const dipahrs_settings_t dipahrs_default_settings;
dipahrs_result_t dipahrs_init(dipahrs_state_t *st);
dipahrs_result_t dipahrs_set_settings(dipahrs_state_t *st, const dipahrs_settings_t *s, dipahrs_field_t *bad_field);
dipahrs_result_t dipahrs_set_calibration(dipahrs_state_t *st, dipahrs_sensor_t sensor, const dipahrs_calibration_t *cal, dipahrs_field_t *bad_field);
dipahrs_result_t dipahrs_update(dipahrs_state_t *st, const dipahrs_raw_t *raw, uint32_t dt_us);
dipahrs_result_t dipahrs_run_block(dipahrs_state_t *st, const dipahrs_raw_t *raw, const uint32_t *dt_us, size_t n, dipahrs_output_t *out);
dipahrs_result_t dipahrs_calibrate(dipahrs_state_t *st);
dipahrs_quaternion_t dipahrs_get_quaternion(const dipahrs_state_t *st);
dipahrs_output_t dipahrs_get_output(const dipahrs_state_t *st);
int dipahrs_settings_size(void);
int dipahrs_state_size(void);
int dipahrs_max_particles(void);

/* primitives (dipahrs/qmath.h, src/rng.c), exported for the bit-exact tests */
int32_t t_mul_s32_s32_q30(int32_t a, int32_t b);
int32_t t_mul_s32_s32_q31(int32_t a, int32_t b);
int32_t t_mul_s32_s16_q15(int32_t a, int16_t b);
int16_t t_mul_s16_q15(int16_t a, int16_t b);
int32_t t_mul_shr(int32_t a, int32_t b, unsigned n);
int32_t t_asr32(int32_t x, unsigned n);
int32_t t_rshr32(int32_t x, unsigned n);
int32_t t_shift32(int32_t x, int s);
int32_t t_sat32(int64_t x);
int32_t t_sum_q30(const int32_t *a, const int32_t *b, unsigned n, unsigned neg);
uint32_t dq_bitlen32(uint32_t x);
uint32_t dq_udiv32(uint32_t n, uint32_t d);
uint64_t dq_udiv64_32(uint64_t n, uint32_t d);
int64_t dq_sdiv64_32_round(int64_t n, uint32_t d);
uint32_t dq_isqrt64(uint64_t x);
int32_t dq_invsqrt_q30(int32_t x);
uint16_t dq_invsqrt_u16(uint16_t m);
int32_t dq_vec3_unit(const int32_t v[3], int32_t u[3]);
int dq_vec3_dir(const int32_t v[3], int32_t u[3]);     /* engineer G; round 3: engineer C */
int32_t dq_vec3_norm16(const int32_t v[3], int32_t u[3]);   /* round 3, engineer C */
void dq_quat_normalize(const int32_t in[4], int32_t out[4]);
void dq_quat_mul(const int32_t a[4], const int32_t b[4], int32_t out[4]);
int32_t dq_atan2_ba(int32_t y, int32_t x);
int32_t dq_asin_ba(int32_t s);
int32_t dq_atan2_fast_ba(int32_t y, int32_t x);   /* measurement (engineer C) */
bool measure_tilt(const int32_t q_prior[4], const int32_t up_e[3], int32_t q_tilt[4], int16_t th[3]);
void quat_rot_z_mul(int32_t angle_ba, const int32_t q[4], int32_t out[4]);
void dq_sincos_ba(int32_t a, int32_t *c, int32_t *s);
uint32_t dq_xorshift32(uint32_t x);
int16_t dq_gauss(uint32_t *lane);
void dq_seed_lanes(uint32_t *lanes, uint32_t seed, unsigned n);
void t_pf_update(dipahrs_state_t *st, const int32_t qp[4], const int32_t qm[4], int32_t shrink, uint32_t dt_us, int32_t out[4]);
/* rotations (engineer B) */
void dq_rotmat(const int32_t q[4], int32_t r[9]);
void dq_rotate(const int32_t r[9], const int32_t v[3], int32_t out[3]);
void dq_rotate_t(const int32_t r[9], const int32_t v[3], int32_t out[3]);
void dq_rotmat14(const int32_t q[4], int16_t r[9]);          /* round 3 */
void dq_rot16(const int16_t m[9], unsigned ctl, const int32_t v[3], int32_t out[3]);
unsigned dq_lpc16(const int32_t qp[4], const int32_t qm[4], int16_t e[9]);
"""

WRAPPER = """
#include "internal.h"
int dipahrs_settings_size(void) { return (int)sizeof(dipahrs_settings_t); }
int dipahrs_state_size(void) { return (int)sizeof(dipahrs_state_t); }
int dipahrs_max_particles(void) { return DIPAHRS_MAX_PARTICLES; }
int32_t t_mul_s32_s32_q30(int32_t a, int32_t b) { return dq_mul_s32_s32_q30(a, b); }
int32_t t_mul_s32_s32_q31(int32_t a, int32_t b) { return dq_mul_s32_s32_q31(a, b); }
int32_t t_mul_s32_s16_q15(int32_t a, int16_t b) { return dq_mul_s32_s16_q15(a, b); }
int16_t t_mul_s16_q15(int16_t a, int16_t b) { return dq_mul_s16_q15(a, b); }
int32_t t_mul_shr(int32_t a, int32_t b, unsigned n) { return dq_mul_s32_s32_shr(a, b, n); }
int32_t t_asr32(int32_t x, unsigned n) { return dq_asr32(x, n); }
int32_t t_rshr32(int32_t x, unsigned n) { return dq_rshr32(x, n); }
int32_t t_shift32(int32_t x, int s) { return dq_shift32(x, s); }
int32_t t_sat32(int64_t x) { return dq_sat32(x); }
int32_t t_sum_q30(const int32_t *a, const int32_t *b, unsigned n, unsigned neg) { return dq_sum_q30(a, b, n, neg); }
void pf_update(dipahrs_state_t *st, const int32_t q_prior[4], const int32_t q_meas[4], const int32_t up_s[3], int32_t shrink_q30, int32_t q_post[4]);
/* one particle-filter step on a state whose dt cache is set for dt_us (tests) */
void t_pf_update(dipahrs_state_t *st, const int32_t qp[4], const int32_t qm[4], int32_t shrink, uint32_t dt_us, int32_t out[4])
{
    dipahrs_raw_t raw = {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}};
    if (st->dt_us != dt_us) (void)dipahrs_update(st, &raw, dt_us);   /* calibrating: sets the dt cache, draws nothing */
    int32_t r[9];
    dq_rotmat(qp, r);
    pf_update(st, qp, qm, r + 6, shrink, out);
}
"""

CDEF = CDEF.replace("%SETTINGS_FIELDS%", " ".join(f"{f.ctype} {f.c_name};" for f in fx.SETTINGS_MAP))

RESULT_NAMES = {0: "ok", -1: "NULL pointer", -2: "out of range", -3: "state not initialised",
                -4: "bad input (dt must be 1..1000000 µs)"}
FIELD_NAMES = ["none"] + [f.c_name for f in fx.SETTINGS_MAP] + fx.EXTRA_FIELDS


class CoreError(DipahrsError):
    """An error code returned by the C core."""

    def __init__(self, msg: str, code: int = 0, field: str = ""):
        super().__init__(msg)
        self.code = code
        self.field = field


class CoreSettingsError(CoreError, SettingsError):
    """A setting or calibration field the C core rejected."""


# ----------------------------------------------------------------------------- building

def _compiler() -> str:
    cc = os.environ.get("DIPAHRS_CC") or ("gcc" if shutil.which("gcc") else "cc")
    if not shutil.which(cc):
        raise DipahrsError(f"no C compiler found (tried {cc!r}); install gcc or set DIPAHRS_CC")
    return cc


def _sources():
    return sorted(SRC.glob("*.c"))


def _digest(variant: str, cc: str) -> str:
    h = hashlib.sha256()
    for p in _sources() + sorted(INCLUDE.rglob("*.h")) + sorted(SRC.glob("*.h")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(CDEF.encode())
    h.update(WRAPPER.encode())
    h.update(repr((STRICT, CAPACITY, VARIANTS[variant])).encode())
    try:
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise DipahrsError(f"C compiler {cc!r} does not run: {e}") from None
    h.update(ver.encode())
    h.update(sys.version.encode())
    return h.hexdigest()[:16]


@contextlib.contextmanager
def _lock(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _find_module(d: Path, name: str) -> Optional[Path]:
    hits = sorted(d.glob(name + ".*.so")) + sorted(d.glob(name + ".so"))
    return hits[0] if hits else None


def build(variant: str = "release", verbose: bool = False) -> Path:
    """Build (if stale) the cffi module of one variant; returns the path of the extension."""
    if variant not in VARIANTS:
        raise DipahrsError(f"unknown core build variant {variant!r} (known: {', '.join(VARIANTS)})")
    import cffi
    cc = _compiler()
    digest = _digest(variant, cc)
    name = f"_dipahrs_core_{variant}_{digest}"
    out_dir = BUILD / variant
    found = _find_module(out_dir, name)
    if found:
        return found
    with _lock(BUILD / f".lock-{variant}"):
        found = _find_module(out_dir, name)
        if found:
            return found
        tmp = Path(tempfile.mkdtemp(prefix=f"tmp-{variant}-", dir=BUILD))
        try:
            v = VARIANTS[variant]
            objs = []
            for src in _sources():
                obj = tmp / (src.stem + ".o")
                cmd = [cc, *STRICT, *CAPACITY, *v["cflags"], f"-I{INCLUDE}", "-c", str(src), "-o", str(obj)]
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode != 0:
                    raise DipahrsError(f"compiling {src.relative_to(ROOT)} failed:\n{r.stderr.strip()}")
                objs.append(str(obj))
            ffi = cffi.FFI()
            ffi.cdef(CDEF)
            ffi.set_source(name, WRAPPER, include_dirs=[str(INCLUDE), str(SRC)], extra_objects=objs,
                           extra_compile_args=[*CAPACITY, *v["cflags"]], extra_link_args=[*v["ldflags"]])
            env_cc = os.environ.get("CC")
            os.environ["CC"] = cc
            try:
                so = ffi.compile(tmpdir=str(tmp), verbose=verbose)
            except Exception as e:  # distutils/setuptools errors carry the compiler output
                raise DipahrsError(f"building the cffi module of the core failed: {e}") from None
            finally:
                if env_cc is None:
                    os.environ.pop("CC", None)
                else:
                    os.environ["CC"] = env_cc
            out_dir.mkdir(parents=True, exist_ok=True)
            final = out_dir / Path(so).name
            os.replace(so, final)
            for old in out_dir.glob(f"_dipahrs_core_{variant}_*"):
                if old != final:
                    with contextlib.suppress(OSError):
                        old.unlink()
            return final
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


_LIBS = {}


def load(variant: Optional[str] = None):
    """(ffi, lib) of a variant (default: ``$DIPAHRS_CORE_VARIANT`` or ``release``)."""
    variant = variant or os.environ.get("DIPAHRS_CORE_VARIANT", "release")
    if variant not in _LIBS:
        path = build(variant)
        spec = importlib.util.spec_from_file_location(path.name.split(".")[0], path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _LIBS[variant] = (mod.ffi, mod.lib)
    return _LIBS[variant]


# ----------------------------------------------------------------------------- calibration

@dataclass(frozen=True)
class CCalibration:
    """One sensor's calibration in the core's integer form: value = A·diag(1/k)·(c − offset),
    value in rad/s (gyr), m/s² (acc) or the trace unit (mag, µT for BROAD)."""

    offset: tuple          # 3 int16 counts
    sensitivity_q16: tuple  # 3 int32: counts per value unit, Q16
    alignment_q14: tuple   # 9 int16: A row-major, Q14

    @property
    def A(self) -> np.ndarray:
        return np.asarray(self.alignment_q14, float).reshape(3, 3) / 2 ** 14

    @property
    def k(self) -> np.ndarray:
        return np.asarray(self.sensitivity_q16, float) / 2 ** 16

    def to_float(self, counts) -> np.ndarray:
        """The float64 conversion the reference gets: A · ((c − offset) / k), exactly these numbers."""
        c = np.asarray(counts, float)
        return ((c - np.asarray(self.offset, float)) / self.k) @ self.A.T

    @classmethod
    def from_sensor(cls, sp) -> "CCalibration":
        """From a :class:`dipahrs.sensors.SensorProfile` (Shimmer's v = R⁻¹K⁻¹(u − b), profile
        units × trace_per_unit): A = R⁻¹, k = K / trace_per_unit."""
        A = np.linalg.inv(np.asarray(sp.alignment, float))
        if np.any(np.abs(A) >= 2.0):
            raise TraceError(f"{sp.name}: alignment inverse has entries beyond ±2 (Q14 range)")
        k = np.asarray(sp.sensitivity, float) / sp.trace_per_unit
        off = np.rint(np.asarray(sp.offset, float)).astype(int)
        return cls(offset=tuple(int(v) for v in off),
                   sensitivity_q16=tuple(int(round(v * 2 ** 16)) for v in k),
                   alignment_q14=tuple(int(round(v * 2 ** 14)) for v in A.ravel()))

    @classmethod
    def identity(cls) -> "CCalibration":
        return cls((0, 0, 0), (65536,) * 3, (16384, 0, 0, 0, 16384, 0, 0, 0, 16384))


def calibrations_from_profile(profile) -> dict:
    from . import sensors
    prof = sensors.get_profile(profile)
    return {k: CCalibration.from_sensor(prof.sensor(k)) for k in fx.SENSORS}


def dt_us_of(dt_s) -> np.ndarray:
    """Time steps (s) → the core's integer µs (rounded; 1..1,000,000)."""
    d = np.rint(np.asarray(dt_s, float) * 1e6)
    if np.any(~np.isfinite(d)) or np.any(d < 1) or np.any(d > fx.DT_MAX_US):
        bad = np.flatnonzero(~np.isfinite(d) | (d < 1) | (d > fx.DT_MAX_US))
        raise TraceError(f"dt: {bad.size} time steps outside 1 µs … 1 s (first at sample {int(bad[0])})")
    return d.astype(np.uint32)


# ----------------------------------------------------------------------------- the core

def _check(lib_result: int, what: str, field_id: int = 0, settings_error: bool = False):
    if lib_result == 0:
        return
    field = FIELD_NAMES[field_id] if 0 <= field_id < len(FIELD_NAMES) else str(field_id)
    msg = f"{what}: {RESULT_NAMES.get(lib_result, f'error {lib_result}')}"
    if field_id:
        msg += f" (field {field})"
    if lib_result == -2 or settings_error:
        raise CoreSettingsError(msg, lib_result, field)
    raise CoreError(msg, lib_result, field)


class Core:
    """The C filter state (caller-owned memory allocated by cffi)."""

    def __init__(self, settings: Optional[Settings] = None, method: str = "proposed",
                 profile=None, calibration: Optional[dict] = None, variant: Optional[str] = None):
        self.ffi, self.lib = load(variant)
        self._st = self.ffi.new("dipahrs_state_t *")
        _check(self.lib.dipahrs_init(self._st), "dipahrs_init")
        self.settings = settings if settings is not None else Settings()
        self.method = method
        self.set_settings(self.settings, method)
        if calibration is None:
            calibration = calibrations_from_profile(profile) if profile is not None else \
                {k: CCalibration.identity() for k in fx.SENSORS}
        self.calibration = {}
        for kind, cal in calibration.items():
            self.set_calibration(kind, cal)

    # settings
    @staticmethod
    def c_fields(settings: Settings, method: str = "proposed") -> dict:
        if method not in METHODS:
            raise SettingsError(f"unknown method {method!r} (known: {', '.join(METHODS)})")
        return fx.c_settings(settings, method)

    def set_settings(self, settings: Settings, method: str = "proposed") -> None:
        fields = self.c_fields(settings, method)
        if fields["particles"] > self.lib.dipahrs_max_particles():
            raise CoreSettingsError(f"setting particles={fields['particles']}: the core is built for at most "
                                    f"{self.lib.dipahrs_max_particles()} (DIPAHRS_MAX_PARTICLES)", -2, "particles")
        self.set_settings_raw(fields)
        self.settings, self.method = settings, method

    def set_settings_raw(self, fields: dict) -> None:
        """Set C settings fields directly (others from the C defaults); errors name the field."""
        s = self.ffi.new("dipahrs_settings_t *")
        s[0] = self.lib.dipahrs_default_settings
        for k, v in fields.items():
            setattr(s, k, v)
        bad = self.ffi.new("dipahrs_field_t *")
        r = self.lib.dipahrs_set_settings(self._st, s, bad)
        if r == -2:
            name = FIELD_NAMES[bad[0]]
            f = fx.FIELD_BY_C.get(name)
            raise CoreSettingsError(f"setting {f.param if f and f.param else name}: value {fields.get(name)!r} "
                                    f"(C field {name}) out of range", r, name)
        _check(r, "dipahrs_set_settings", bad[0])

    def set_calibration(self, kind: str, cal: CCalibration) -> None:
        if kind not in fx.SENSORS:
            raise SettingsError(f"sensor kind must be one of {fx.SENSORS}, not {kind!r}")
        c = self.ffi.new("dipahrs_calibration_t *")
        try:
            c.offset_counts = list(cal.offset)
            c.sensitivity_q16 = list(cal.sensitivity_q16)
            c.alignment_q14 = list(cal.alignment_q14)
        except OverflowError as e:
            raise CoreSettingsError(f"{kind} calibration: a value does not fit its C field ({e})", -2) from None
        bad = self.ffi.new("dipahrs_field_t *")
        r = self.lib.dipahrs_set_calibration(self._st, fx.SENSORS.index(kind), c, bad)
        if r != 0:
            _check(r, f"{kind} calibration", bad[0], settings_error=True)
        self.calibration[kind] = cal

    def calibrate(self) -> None:
        """Restart the rest calibration."""
        _check(self.lib.dipahrs_calibrate(self._st), "dipahrs_calibrate")

    @property
    def quaternion(self) -> np.ndarray:
        q = self.lib.dipahrs_get_quaternion(self._st)
        return np.array([q.w, q.x, q.y, q.z], float) / 2 ** 30

    # one sample
    def update(self, gyr, acc, mag, dt_us: int) -> Sample:
        raw = self.ffi.new("dipahrs_raw_t *")
        try:
            raw.gyr = [int(v) for v in gyr]
            raw.acc = [int(v) for v in acc]
            raw.mag = [int(v) for v in mag]
        except OverflowError:
            raise TraceError("update: counts must be int16") from None
        if not (0 <= int(dt_us) <= 0xFFFFFFFF):
            raise TraceError(f"update: dt_us={dt_us} is not a uint32")
        _check(self.lib.dipahrs_update(self._st, raw, int(dt_us)), "dipahrs_update")
        o = _outputs(self.ffi, self.lib.dipahrs_get_output(self._st))
        return Sample(q=o.q[0], distorted=bool(o.distorted[0]), fired=int(o.fired[0]),
                      quasistatic=bool(o.quasistatic[0]), calibrating=bool(o.calibrating[0]),
                      k=float(o.k[0]), norm_dev=float(o.norm_dev[0]), dip_dev=float(o.dip_dev[0]),
                      dpsi=float(o.dpsi[0]))

    # a block
    def _run_block(self, gyr, acc, mag, dt_us):
        """One ``dipahrs_run_block`` call over int16 counts (N, 3) ×3 and dt in µs (N,);
        returns (cffi output array, N). Bad shapes, non-int16 counts and dt out of range raise
        :class:`TraceError`."""
        g, a, m = (np.asarray(x) for x in (gyr, acc, mag))
        n = g.shape[0] if g.ndim == 2 else -1
        for name, x in (("gyr", g), ("acc", a), ("mag", m)):
            if x.shape != (n, 3):
                raise TraceError(f"{name}: expected shape ({n}, 3), got {x.shape}")
            if x.dtype != np.int16 and (np.any(x < -32768) or np.any(x > 32767) or np.any(x != np.rint(x))):
                raise TraceError(f"{name}: counts must be int16")
        d = np.ascontiguousarray(np.broadcast_to(np.asarray(dt_us), (n,)), dtype=np.uint32)
        raw = np.empty((n, 9), np.int16)
        raw[:, 0:3], raw[:, 3:6], raw[:, 6:9] = g, a, m
        outbuf = self.ffi.new("dipahrs_output_t[]", max(n, 1))
        r = self.lib.dipahrs_run_block(self._st, self.ffi.cast("dipahrs_raw_t *", self.ffi.from_buffer(raw)),
                                       self.ffi.cast("uint32_t *", self.ffi.from_buffer(d)), n, outbuf)
        if r == -4:
            bad = np.flatnonzero((d == 0) | (d > fx.DT_MAX_US))
            raise TraceError(f"dt: {bad.size} time steps outside 1 µs … 1 s (first at sample {int(bad[0])})")
        _check(r, "dipahrs_run_block")
        return outbuf, n

    def run_counts(self, gyr, acc, mag, dt_us) -> Output:
        """Run int16 counts (N, 3) ×3 and dt in µs (N,) through the core in one C call."""
        outbuf, n = self._run_block(gyr, acc, mag, dt_us)
        return _outputs(self.ffi, outbuf, n)

    def run_counts_raw(self, gyr, acc, mag, dt_us) -> np.ndarray:
        """As :meth:`run_counts`, but the C outputs as they are (a structured array with
        fields q (4 int32, Q30), k, nd, dd, dp (int32), flags, fired (uint8))."""
        outbuf, n = self._run_block(gyr, acc, mag, dt_us)
        return np.frombuffer(self.ffi.buffer(outbuf, self.ffi.sizeof("dipahrs_output_t") * n),
                             dtype=_out_dtype(self.ffi), count=n).copy()


def mcu_setup(qz: "Quantised", settings: Optional[Settings] = None, method: str = "proposed"):
    """What the MSP430 filter bench image (firmware/ports/msp430/bench/filter_kernel.c) needs
    to run ``qz`` with ``settings``: the C settings fields it carries and the three
    calibrations. Raises :class:`CoreSettingsError` if another field differs from the
    core's default (the image takes every other setting from dipahrs_default_settings)."""
    from .mspsim import FILTER_SETUP_FIELDS
    s = settings if settings is not None else Settings()
    fields = Core.c_fields(s, method)
    ffi, lib = load()
    d = lib.dipahrs_default_settings
    other = [k for k, v in fields.items() if k not in FILTER_SETUP_FIELDS and int(getattr(d, k)) != int(v)]
    if other:
        raise CoreSettingsError("the MSP430 filter bench takes only " + ", ".join(FILTER_SETUP_FIELDS)
                                + " from the host; these settings differ from the core's defaults: "
                                + ", ".join(other), -2, other[0])
    full = {k: int(getattr(d, k)) for k in FILTER_SETUP_FIELDS}
    full.update({k: int(v) for k, v in fields.items() if k in FILTER_SETUP_FIELDS})
    return full, [qz.calibration[k] for k in fx.SENSORS]


def _out_dtype(ffi):
    return np.dtype({"names": ["q", "k", "nd", "dd", "dp", "flags", "fired"],
                     "formats": [(np.int32, 4), np.int32, np.int32, np.int32, np.int32, np.uint8, np.uint8],
                     "offsets": [ffi.offsetof("dipahrs_output_t", f) for f in
                                 ("q", "k_q30", "norm_dev_q16", "dip_dev_ba", "dpsi_ba", "flags", "fired")],
                     "itemsize": ffi.sizeof("dipahrs_output_t")})


def _outputs(ffi, buf, n: int = 1) -> Output:
    if not isinstance(buf, ffi.CData) or ffi.typeof(buf).kind != "array":
        one = ffi.new("dipahrs_output_t[]", 1)
        one[0] = buf
        buf = one
    a = np.frombuffer(ffi.buffer(buf, ffi.sizeof("dipahrs_output_t") * n), dtype=_out_dtype(ffi), count=n)
    dd = a["dd"].astype(float) * (math.pi / 2 ** 31)
    dd[a["dd"] == fx.DIP_NONE] = np.nan
    return Output(q=a["q"].astype(float) / 2 ** 30, distorted=(a["flags"] & 1).astype(bool),
                  fired=a["fired"].astype(np.int8), quasistatic=(a["flags"] & 2).astype(bool),
                  calibrating=(a["flags"] & 4).astype(bool), k=a["k"].astype(float) / 2 ** 30,
                  norm_dev=a["nd"].astype(float) / 2 ** 16, dip_dev=dd,
                  dpsi=a["dp"].astype(float) * (math.pi / 2 ** 31))


# ----------------------------------------------------------------------------- traces

def choose_profile(trace) -> str:
    """The sensor profile for a physical trace: Shimmer2r unless its gyroscopes (±500 °/s) or
    accelerometer (±6 g) would saturate, then Shimmer3 (±2000 °/s, ±8 g)."""
    from . import sensors
    p2 = sensors.get_profile("shimmer2r")
    for kind in ("gyr", "acc"):
        sp = p2.sensor(kind)
        s = sp.sensing(np.asarray(getattr(trace, kind), float))
        lo, hi = sp.saturation
        if np.any(s < lo) or np.any(s > hi):
            return "shimmer3"
    return "shimmer2r"


@dataclass
class Quantised:
    """The node's input (counts, dt µs, integer calibration) and its float twin for the reference."""

    name: str
    profile: str
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray
    dt_us: np.ndarray
    calibration: dict
    float_trace: object          # dipahrs.traces.Trace with the exact float conversion of the counts


def quantise(trace_or_raw, profile=None) -> Quantised:
    """Counts for the core and the identical input, converted in float64, for the reference."""
    from . import sensors
    from .traces import Trace
    if isinstance(trace_or_raw, sensors.RawTrace):
        raw = trace_or_raw
        prof = raw.profile
    else:
        prof = sensors.get_profile(profile if profile is not None else choose_profile(trace_or_raw))
        raw = sensors.to_counts(trace_or_raw, prof)
    cal = calibrations_from_profile(prof)
    dt_us = dt_us_of(raw.dt)
    t = np.concatenate([[0.0], np.cumsum(dt_us[1:] * 1e-6)]) if len(dt_us) else np.zeros(0)
    vals = {k: cal[k].to_float(raw.counts(k)) for k in fx.SENSORS}
    ft = Trace(name=raw.name, t=t, rate=1e6 / float(dt_us[0]) if len(dt_us) else raw.rate,
               quat=raw.quat, movement=raw.movement, source=raw.source,
               meta=dict(raw.meta, profile=prof.name), **vals)
    return Quantised(name=raw.name, profile=prof.name, gyr=np.asarray(raw.gyr, np.int16),
                     acc=np.asarray(raw.acc, np.int16), mag=np.asarray(raw.mag, np.int16),
                     dt_us=dt_us, calibration=cal, float_trace=ft)


def run(trace_or_raw, settings: Optional[Settings] = None, method: str = "proposed", profile=None,
        variant: Optional[str] = None) -> Output:
    """Run a whole trace through a fresh C core (one C call); ``dipahrs.reference.run``'s result
    type. A physical :class:`~dipahrs.traces.Trace` is first quantised with ``profile``
    (default: :func:`choose_profile`); a :class:`dipahrs.sensors.RawTrace` is used as it is."""
    qz = trace_or_raw if isinstance(trace_or_raw, Quantised) else quantise(trace_or_raw, profile)
    core = Core(settings, method, calibration=qz.calibration, variant=variant)
    return core.run_counts(qz.gyr, qz.acc, qz.mag, qz.dt_us)


def run_float(qz: Quantised, settings: Optional[Settings] = None, method: str = "proposed") -> Output:
    """The float reference on exactly the same input (the float twin of the counts, dt from µs)."""
    from .reference import Filter
    f = Filter(settings, method)
    return f.run(qz.float_trace.gyr, qz.float_trace.acc, qz.float_trace.mag, qz.dt_us * 1e-6)


def prepare(trace_or_raw, settings: Optional[Settings] = None, method: str = "proposed", profile=None,
            variant: Optional[str] = None):
    """Quantise once and return a callable that runs the whole trace through a fresh C core
    (one C call) — what a throughput benchmark should time."""
    qz = trace_or_raw if isinstance(trace_or_raw, Quantised) else quantise(trace_or_raw, profile)
    s = settings if settings is not None else Settings()
    load(variant)

    def go() -> Output:
        return Core(s, method, calibration=qz.calibration, variant=variant).run_counts(
            qz.gyr, qz.acc, qz.mag, qz.dt_us)
    return go
