"""Shimmer sensor profiles: physical units <-> raw int16 counts, with saturation.

Shimmer's calibration model, per sensor (accelerometer, gyroscope, magnetometer), as in
Shimmer's instrument drivers (``calibrateInertialSensorData``) and its 9DoF calibration tool::

    v = R⁻¹ · K⁻¹ · (u − b)          (calibrated, device frame)
    u = K · R · v + b                (what the sensor outputs; rounded, saturated)

``u`` raw counts (3-vector, one per sensing axis), ``b`` offset vector (counts), ``K = diag(k)``
sensitivity (counts per unit, per sensing axis), ``R`` alignment matrix (rows: the sensing axes
expressed in the device frame; orthonormal only approximately after a real calibration). So
``s = R·v`` is the field along the chip's own axes, and ``k·s + b`` the count the ADC sees.

Units of a profile are Shimmer's calibrated units (m/s², °/s, gauss); :class:`Trace` units are
m/s², rad/s and µT. :attr:`SensorProfile.trace_per_unit` converts. Saturation is modelled as
the hardware does it: an analog sensing element clips at its range (Shimmer2r accelerometer and
gyroscopes, MPU9150 and LSM303DLHC accelerometer full scale), the ADC or output register clamps
at its code limits, and the HMC5843 / LSM303DLHC magnetometers write the overflow code −4096
on an axis whose reading leaves −2048…2047. See ``docs/SENSORS.md`` for the numbers and their
sources.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Union

import numpy as np

from .errors import SettingsError, TraceError
from .traces import Trace, time_steps

G_MPS2 = 9.80665          # standard gravity, used to express ranges in g
UT_PER_GAUSS = 100.0      # 1 G = 100 µT
KINDS = ("acc", "gyr", "mag")
INT16_MIN, INT16_MAX = -32768, 32767


@dataclass(frozen=True, eq=False)
class SensorProfile:
    """One three-axis sensor: its output format, calibration and saturation behaviour.

    Counts are per *sensing axis* (the chip's axes), values per *device axis*.
    """

    name: str                     # e.g. "Shimmer2r gyroscope (IDG-500 + ISZ-500)"
    kind: str                     # "acc" | "gyr" | "mag"
    part: str                     # sensor part number
    unit: str                     # calibrated unit: "m/s²", "°/s", "G"
    trace_per_unit: float         # Trace units per profile unit (rad/s per °/s, µT per G, 1)
    range: float                  # nominal ± full scale, profile unit
    bits: int                     # output resolution (ADC bits or register bits)
    count_min: int                # lowest valid output code
    count_max: int                # highest valid output code
    offset: np.ndarray            # b (3,), counts
    sensitivity: np.ndarray       # k (3,), counts per profile unit (per sensing axis)
    alignment: np.ndarray         # R (3, 3): s = R @ v
    clip: Optional[float] = None  # sensing element saturates at ± this (profile unit); None: only the codes limit
    step: int = 1                 # counts per LSB (16 for a 12-bit value left-justified in 16 bits)
    overflow_code: Optional[int] = None  # code written on an overflowing axis; None: clamp to the limits
    noise_density: Optional[float] = None  # profile unit / √Hz, when the datasheet gives one
    source: str = ""              # where the numbers come from
    _alignment_inv: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise SettingsError(f"sensor profile {self.name!r}: kind must be one of {KINDS}, not {self.kind!r}")
        off = np.asarray(self.offset, dtype=float).reshape(3)
        sens = np.asarray(self.sensitivity, dtype=float).reshape(3)
        R = np.asarray(self.alignment, dtype=float).reshape(3, 3)
        if not np.all(np.isfinite(sens)) or np.any(sens <= 0):
            raise SettingsError(f"sensor profile {self.name!r}: sensitivity must be positive and finite, got {sens.tolist()}")
        if not np.all(np.isfinite(off)):
            raise SettingsError(f"sensor profile {self.name!r}: offset must be finite, got {off.tolist()}")
        if not np.all(np.isfinite(R)) or abs(np.linalg.det(R)) < 1e-3:
            raise SettingsError(f"sensor profile {self.name!r}: alignment matrix is singular or not finite")
        if not (INT16_MIN <= self.count_min < self.count_max <= INT16_MAX):
            raise SettingsError(f"sensor profile {self.name!r}: code limits {self.count_min}..{self.count_max} "
                                "must lie within int16")
        if self.step < 1 or self.count_min % self.step or self.count_max % self.step:
            raise SettingsError(f"sensor profile {self.name!r}: code limits must be multiples of the step {self.step}")
        if self.overflow_code is not None and not (INT16_MIN <= self.overflow_code <= INT16_MAX):
            raise SettingsError(f"sensor profile {self.name!r}: overflow code {self.overflow_code} is not an int16")
        if np.any(off < self.count_min) or np.any(off > self.count_max):
            raise SettingsError(f"sensor profile {self.name!r}: offset {off.tolist()} lies outside the codes "
                                f"{self.count_min}..{self.count_max}")
        if self.range <= 0 or (self.clip is not None and self.clip <= 0):
            raise SettingsError(f"sensor profile {self.name!r}: range and clip must be positive")
        object.__setattr__(self, "offset", off)
        object.__setattr__(self, "sensitivity", sens)
        object.__setattr__(self, "alignment", R)
        object.__setattr__(self, "_alignment_inv", np.linalg.inv(R))
        for a in (self.offset, self.sensitivity, self.alignment, self._alignment_inv):
            a.setflags(write=False)

    # --- facts derived from the calibration -------------------------------------------------
    @property
    def lsb(self) -> np.ndarray:
        """Value of one output LSB per sensing axis (profile unit)."""
        return self.step / self.sensitivity

    @property
    def saturation(self) -> np.ndarray:
        """(2, 3) lowest and highest value per sensing axis (profile unit) that still reads
        without saturating: the tighter of the element's clip (inclusive) and the output code
        limits (half a code beyond the last valid code, exclusive, since counts round to nearest).
        """
        half = 0.5 * self.step
        lo = (self.count_min - half - self.offset) / self.sensitivity
        hi = (self.count_max + half - self.offset) / self.sensitivity
        if self.clip is not None:
            lo = np.maximum(lo, -self.clip)
            hi = np.minimum(hi, self.clip)
        return np.stack([lo, hi])

    def replace(self, **changes) -> "SensorProfile":
        """A copy with some fields changed (e.g. another calibration)."""
        changes.setdefault("_alignment_inv", None)
        return dataclasses.replace(self, **changes)

    # --- the two directions -----------------------------------------------------------------
    def sensing(self, values) -> np.ndarray:
        """Device-frame values in trace units (N, 3) → sensing-axis values in profile units."""
        v = np.asarray(values, dtype=float) / self.trace_per_unit
        return v @ self.alignment.T

    def to_counts(self, values):
        """Device-frame values (trace units, (N, 3)) → ``(counts int16 (N, 3), saturated bool (N, 3))``.

        Rounds to the nearest code (halves up: ``floor(x/step + ½)·step``), clips at the sensing
        element's range, then clamps at the output code limits or writes the overflow code.
        """
        v = np.asarray(values, dtype=float)
        if v.ndim != 2 or v.shape[1] != 3:
            raise TraceError(f"{self.name}: expected an (N, 3) array, got shape {v.shape}")
        s = self.sensing(v)
        over = np.zeros(s.shape, dtype=bool)
        if self.clip is not None:
            # a value equal to the range (within float round-off of unit conversions) is in range
            over |= np.abs(s) > self.clip * (1.0 + 1e-12)
            s = np.clip(s, -self.clip, self.clip)
        x = s * self.sensitivity + self.offset
        code = np.floor(x / self.step + 0.5) * self.step
        rail = (code > self.count_max) | (code < self.count_min)
        over |= rail
        if self.overflow_code is None:
            code = np.clip(code, self.count_min, self.count_max)
        else:
            code = np.where(rail, float(self.overflow_code), np.clip(code, self.count_min, self.count_max))
        return code.astype(np.int16), over

    def from_counts(self, counts) -> np.ndarray:
        """Raw counts (N, 3) → calibrated device-frame values in trace units, float64."""
        u = np.asarray(counts, dtype=float)
        s = (u - self.offset) / self.sensitivity
        return (s @ self._alignment_inv.T) * self.trace_per_unit


@dataclass(frozen=True, eq=False)
class DeviceProfile:
    """A sensor node's three inertial/magnetic sensors."""

    name: str
    acc: SensorProfile
    gyr: SensorProfile
    mag: SensorProfile
    description: str = ""

    def sensor(self, kind: str) -> SensorProfile:
        if kind not in KINDS:
            raise SettingsError(f"sensor kind must be one of {KINDS}, not {kind!r}")
        return getattr(self, kind)

    def replace(self, **changes) -> "DeviceProfile":
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------------------------------
# Shimmer2r: MSP430F1611, analog accelerometer and gyroscopes on the 12-bit ADC, HMC5843.
# Default calibration values are Shimmer's own defaults (Shimmer Java/Android/C# drivers).

# Shimmer default sensitivities, counts per m/s², per accelerometer range. The Shimmer2r's
# MMA7361 offers ±1.5 g and ±6 g; ±2 g and ±4 g are the Shimmer2's MMA7260Q settings.
SHIMMER2R_ACCEL_COUNTS_PER_MPS2 = {1.5: 101.0, 2.0: 76.0, 4.0: 38.0, 6.0: 25.0}
SHIMMER2R_ACCEL_ALIGNMENT = ((-1, 0, 0), (0, -1, 0), (0, 0, 1))
SHIMMER2R_GYRO_ALIGNMENT = ((0, -1, 0), (-1, 0, 0), (0, 0, -1))
SHIMMER2R_MAG_ALIGNMENT = ((1, 0, 0), (0, 1, 0), (0, 0, -1))
# HMC5843 datasheet, configuration register B: ± field range (G) → gain (counts per gauss).
HMC5843_GAIN_COUNTS_PER_GAUSS = {0.7: 1620.0, 1.0: 1300.0, 1.5: 970.0, 2.0: 780.0,
                                 3.2: 530.0, 3.8: 460.0, 4.5: 390.0, 6.5: 280.0}
HMC5843_OVERFLOW = -4096

# Shimmer3: MPU9150 gyroscope, LSM303DLHC accelerometer ("wide range") and magnetometer.
MPU9150_GYRO_LSB_PER_DPS = {250.0: 131.0, 500.0: 65.5, 1000.0: 32.8, 2000.0: 16.4}
# LSM303DLHC accelerometer: 12-bit value left-justified in 16 bits (low 4 bits 0); Shimmer's
# default sensitivities in 16-bit counts per m/s² (1 / 2 / 4 / 12 mg per 12-bit LSB).
LSM303DLHC_ACCEL_COUNTS_PER_MPS2 = {2.0: 1631.0, 4.0: 815.0, 8.0: 408.0, 16.0: 135.0}
# LSM303DLHC magnetometer (datasheet DS7202): range (G) → (x/y gain, z gain), LSB per gauss.
LSM303DLHC_MAG_GAIN = {1.3: (1100.0, 980.0), 1.9: (855.0, 760.0), 2.5: (670.0, 600.0),
                       4.0: (450.0, 400.0), 4.7: (400.0, 355.0), 5.6: (330.0, 295.0),
                       8.1: (230.0, 205.0)}
SHIMMER3_GYRO_ALIGNMENT = ((0, -1, 0), (-1, 0, 0), (0, 0, -1))
SHIMMER3_ACCEL_ALIGNMENT = ((-1, 0, 0), (0, 1, 0), (0, 0, -1))
SHIMMER3_MAG_ALIGNMENT = ((-1, 0, 0), (0, 1, 0), (0, 0, -1))

_SHIMMER_SRC = "Shimmer instrument-driver default calibration"


def _pick(table: dict, value: float, setting: str):
    for k, v in table.items():
        if math.isclose(k, float(value), rel_tol=0, abs_tol=1e-9):
            return k, v
    allowed = ", ".join(f"{k:g}" for k in table)
    raise SettingsError(f"{setting} = {value!r} is not a setting of this sensor; choose one of {allowed}")


def shimmer2r(accel_range_g: float = 6.0, mag_range_gauss: float = 1.0) -> DeviceProfile:
    """Shimmer2r: accelerometer ±1.5/2/4/**6** g, gyroscopes ±500 °/s, HMC5843 at ±**1.0** G.

    ±6 g is the default because BROAD's and the paper's motions reach 3–3.5 g on one axis
    (±1.5 g and ±2 g clip even BROAD's slow trials), and ±6 g is the wider of the two ranges
    the Shimmer2r's MMA7361 really has. ±1.0 G is the HMC5843's power-on gain.
    """
    rng, k_acc = _pick(SHIMMER2R_ACCEL_COUNTS_PER_MPS2, accel_range_g, "Shimmer2r accel_range_g")
    mrng, k_mag = _pick(HMC5843_GAIN_COUNTS_PER_GAUSS, mag_range_gauss, "Shimmer2r mag_range_gauss")
    acc = SensorProfile(
        name=f"Shimmer2r accelerometer (±{rng:g} g)", kind="acc",
        part="MMA7361" if rng in (1.5, 6.0) else "MMA7260Q", unit="m/s²", trace_per_unit=1.0,
        range=rng * G_MPS2, clip=rng * G_MPS2, bits=12, count_min=0, count_max=4095,
        offset=(2048, 2048, 2048), sensitivity=(k_acc,) * 3, alignment=SHIMMER2R_ACCEL_ALIGNMENT,
        source=_SHIMMER_SRC + " (SensitivityMatrixAccel*Shimmer2, OffsetVectorAccelShimmer2)",
    )
    gyr = SensorProfile(
        name="Shimmer2r gyroscope (±500 °/s)", kind="gyr", part="IDG-500 + ISZ-500 (analog, 2.0 mV per °/s)",
        unit="°/s", trace_per_unit=math.pi / 180.0, range=500.0, clip=500.0, bits=12,
        count_min=0, count_max=4095, offset=(1843, 1843, 1843), sensitivity=(2.73,) * 3,
        alignment=SHIMMER2R_GYRO_ALIGNMENT,
        source=_SHIMMER_SRC + " (SensitivityMatrixGyroShimmer2, OffsetVectorGyroShimmer2)",
    )
    mag = SensorProfile(
        name=f"Shimmer2r magnetometer (±{mrng:g} G)", kind="mag", part="HMC5843", unit="G",
        trace_per_unit=UT_PER_GAUSS, range=mrng, clip=None, bits=12, count_min=-2048, count_max=2047,
        overflow_code=HMC5843_OVERFLOW, offset=(0, 0, 0), sensitivity=(k_mag,) * 3,
        alignment=SHIMMER2R_MAG_ALIGNMENT,
        source="HMC5843 datasheet gain table; alignment from " + _SHIMMER_SRC,
    )
    extra = [f"acc±{rng:g}g"] * (rng != 6.0) + [f"mag±{mrng:g}G"] * (mrng != 1.0)
    return DeviceProfile(
        name="shimmer2r" + (f"({','.join(extra)})" if extra else ""), acc=acc, gyr=gyr, mag=mag,
        description=f"Shimmer2r, accel ±{rng:g} g, gyro ±500 °/s, HMC5843 ±{mrng:g} G",
    )


def shimmer3(accel_range_g: float = 8.0, gyro_range_dps: float = 2000.0,
             mag_range_gauss: float = 1.3) -> DeviceProfile:
    """Shimmer3: LSM303DLHC accelerometer ±2/4/**8**/16 g, MPU9150 ±250…**2000** °/s, LSM303DLHC
    magnetometer ±**1.3**…8.1 G (z gain lower than x/y).

    ±2000 °/s covers BROAD's fast trials (up to ~1450 °/s on one axis); ±8 g covers every BROAD
    trial but the peaks of fast translation (16) and tapping (24).
    """
    arng, k_acc = _pick(LSM303DLHC_ACCEL_COUNTS_PER_MPS2, accel_range_g, "Shimmer3 accel_range_g")
    grng, k_gyr = _pick(MPU9150_GYRO_LSB_PER_DPS, gyro_range_dps, "Shimmer3 gyro_range_dps")
    mrng, (kxy, kz) = _pick(LSM303DLHC_MAG_GAIN, mag_range_gauss, "Shimmer3 mag_range_gauss")
    acc = SensorProfile(
        name=f"Shimmer3 wide-range accelerometer (±{arng:g} g)", kind="acc", part="LSM303DLHC",
        unit="m/s²", trace_per_unit=1.0, range=arng * G_MPS2, clip=arng * G_MPS2, bits=12,
        count_min=-32768, count_max=32752, step=16, offset=(0, 0, 0), sensitivity=(k_acc,) * 3,
        alignment=SHIMMER3_ACCEL_ALIGNMENT,
        source=_SHIMMER_SRC + " (SensitivityMatrixWideRangeAccel*Shimmer3); LSM303DLHC left-justified output",
    )
    gyr = SensorProfile(
        name=f"Shimmer3 gyroscope (±{grng:g} °/s)", kind="gyr", part="MPU9150", unit="°/s",
        trace_per_unit=math.pi / 180.0, range=grng, clip=grng, bits=16, count_min=INT16_MIN,
        count_max=INT16_MAX, offset=(0, 0, 0), sensitivity=(k_gyr,) * 3,
        alignment=SHIMMER3_GYRO_ALIGNMENT, noise_density=0.005,
        source=_SHIMMER_SRC + " (SensitivityMatrixGyro*Shimmer3); MPU-9150 product specification",
    )
    mag = SensorProfile(
        name=f"Shimmer3 magnetometer (±{mrng:g} G)", kind="mag", part="LSM303DLHC", unit="G",
        trace_per_unit=UT_PER_GAUSS, range=mrng, clip=None, bits=12, count_min=-2048, count_max=2047,
        overflow_code=HMC5843_OVERFLOW, offset=(0, 0, 0), sensitivity=(kxy, kxy, kz),
        alignment=SHIMMER3_MAG_ALIGNMENT,
        source="LSM303DLHC datasheet gain table; alignment from " + _SHIMMER_SRC,
    )
    extra = ([f"acc±{arng:g}g"] * (arng != 8.0) + [f"gyr±{grng:g}dps"] * (grng != 2000.0)
             + [f"mag±{mrng:g}G"] * (mrng != 1.3))
    return DeviceProfile(
        name="shimmer3" + (f"({','.join(extra)})" if extra else ""), acc=acc, gyr=gyr, mag=mag,
        description=f"Shimmer3, LSM303DLHC accel ±{arng:g} g, MPU9150 ±{grng:g} °/s, "
                    f"LSM303DLHC mag ±{mrng:g} G",
    )


def shimmer2r_example(accel_range_g: float = 6.0, mag_range_gauss: float = 1.0) -> DeviceProfile:
    """Shimmer2r with a realistic per-unit calibration (offsets a few tens of counts off,
    sensitivities a few % off, axes 1–2° misaligned and not quite orthogonal), in the form
    Shimmer's 9DoF calibration tool writes. Exercises the whole ``R⁻¹K⁻¹(u − b)`` path."""
    base = shimmer2r(accel_range_g, mag_range_gauss)
    k_acc = base.acc.sensitivity[0]
    k_mag = base.mag.sensitivity[0]
    acc = base.acc.replace(
        name=base.acc.name + ", example calibration",
        offset=(2031.0, 2064.0, 2019.0),
        sensitivity=(k_acc * 1.021, k_acc * 0.984, k_acc * 1.012),
        alignment=((-0.9998, 0.0150, -0.0120), (-0.0210, -0.9996, 0.0170), (0.0100, -0.0200, 0.9997)),
    )
    gyr = base.gyr.replace(
        name=base.gyr.name + ", example calibration",
        offset=(1868.0, 1821.0, 1850.0),
        sensitivity=(2.79, 2.68, 2.75),
        alignment=((0.0200, -0.9997, 0.0150), (-0.9995, -0.0250, 0.0190), (0.0130, -0.0170, -0.9998)),
    )
    mag = base.mag.replace(
        name=base.mag.name + ", example calibration",
        offset=(-37.0, 52.0, 18.0),
        sensitivity=(k_mag * 0.962, k_mag * 1.031, k_mag * 0.994),
        alignment=((0.9996, 0.0220, -0.0160), (-0.0180, 0.9997, 0.0140), (0.0150, -0.0120, -0.9998)),
    )
    return DeviceProfile(name=base.name.replace("shimmer2r", "shimmer2r-example", 1), acc=acc, gyr=gyr, mag=mag,
                         description=base.description + ", example (non-identity) calibration")


PROFILES = {"shimmer2r": shimmer2r, "shimmer3": shimmer3, "shimmer2r-example": shimmer2r_example}


def get_profile(profile: Union[str, DeviceProfile, None] = None) -> DeviceProfile:
    """A :class:`DeviceProfile` from a name in :data:`PROFILES` (default ``"shimmer2r"``)."""
    if profile is None:
        return shimmer2r()
    if isinstance(profile, DeviceProfile):
        return profile
    try:
        return PROFILES[str(profile)]()
    except KeyError:
        raise SettingsError(f"unknown sensor profile {profile!r}; choose one of {', '.join(PROFILES)}") from None


# ---------------------------------------------------------------------------------------------
@dataclass
class RawTrace:
    """A trace as the node sees it: int16 counts per sensor and the profile that made them."""

    name: str
    t: np.ndarray                 # (N,) s
    rate: float                   # Hz (nominal)
    acc: np.ndarray               # (N, 3) int16 counts, sensing axes
    gyr: np.ndarray               # (N, 3) int16
    mag: np.ndarray               # (N, 3) int16
    profile: DeviceProfile
    acc_sat: np.ndarray           # (N, 3) bool: this axis saturated
    gyr_sat: np.ndarray
    mag_sat: np.ndarray
    quat: Optional[np.ndarray] = None      # truth, carried along (w x y z, sensor → ENU)
    movement: Optional[np.ndarray] = None
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def profile_name(self) -> str:
        return self.profile.name

    @property
    def dt(self) -> np.ndarray:
        """Per-sample time step (s); the first sample uses the nominal 1/rate."""
        return time_steps(self.t, self.rate)

    def counts(self, kind: str) -> np.ndarray:
        if kind not in KINDS:
            raise SettingsError(f"sensor kind must be one of {KINDS}, not {kind!r}")
        return getattr(self, kind)

    def saturated(self, kind: str) -> np.ndarray:
        """(N,) bool: samples where any axis of sensor ``kind`` saturated."""
        if kind not in KINDS:
            raise SettingsError(f"sensor kind must be one of {KINDS}, not {kind!r}")
        return getattr(self, kind + "_sat").any(axis=1)


def _check_finite(trace: Trace, kind: str, a: np.ndarray) -> None:
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] != len(trace):
        raise TraceError(f"trace {trace.name!r}: {kind} must have shape ({len(trace)}, 3), got {a.shape}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise TraceError(f"trace {trace.name!r}: {kind} has non-finite values ({int(bad.sum())} samples, "
                         f"first at sample {i}); cannot convert to counts")


def to_counts(trace: Trace, profile: Union[str, DeviceProfile, None] = None) -> RawTrace:
    """Quantise a physical trace (m/s², rad/s, µT) into the counts ``profile`` would output.

    Rounds to the nearest code, saturates as the hardware does, and marks saturated axes.
    """
    prof = get_profile(profile)
    out = {}
    for kind in KINDS:
        a = np.asarray(getattr(trace, kind), dtype=float)
        _check_finite(trace, kind, a)
        out[kind], out[kind + "_sat"] = prof.sensor(kind).to_counts(a)
    return RawTrace(
        name=trace.name, t=np.asarray(trace.t, dtype=float), rate=float(trace.rate), profile=prof,
        quat=trace.quat, movement=trace.movement, source=trace.source, meta=dict(trace.meta), **out,
    )


def from_counts(raw: RawTrace, profile: Union[str, DeviceProfile, None] = None) -> Trace:
    """Calibrate raw counts back into a :class:`Trace` (float64, m/s², rad/s, µT).

    Uses ``raw.profile`` unless another profile is given (e.g. a deliberately wrong calibration).
    """
    prof = raw.profile if profile is None else get_profile(profile)
    vals = {k: prof.sensor(k).from_counts(raw.counts(k)) for k in KINDS}
    meta = dict(raw.meta)
    meta["profile"] = prof.name
    meta["saturated"] = {k: raw.saturated(k) for k in KINDS}
    return Trace(name=raw.name, t=raw.t.copy(), rate=raw.rate, quat=raw.quat, movement=raw.movement,
                 source=raw.source, meta=meta, **vals)


def quantise(trace: Trace, profile: Union[str, DeviceProfile, None] = None) -> Trace:
    """``from_counts(to_counts(trace))``; the :class:`RawTrace` is kept in ``meta["raw"]``."""
    raw = to_counts(trace, profile)
    out = from_counts(raw)
    out.meta["raw"] = raw
    return out


def saturation_fraction(raw: RawTrace, mask: Optional[np.ndarray] = None) -> Dict[str, float]:
    """Fraction of samples (optionally only where ``mask``) with any axis saturated, per sensor."""
    sel = slice(None) if mask is None else np.asarray(mask, dtype=bool)
    out = {}
    for k in KINDS:
        s = raw.saturated(k)[sel]
        out[k] = float(s.mean()) if s.size else 0.0
    return out


# ---------------------------------------------------------------------------------------------
# CLI: `dipahrs sensors [--profile P] [TRACE ...]`
def _profile_rows(prof: DeviceProfile):
    for kind in KINDS:
        s = prof.sensor(kind)
        lo, hi = s.saturation
        yield (kind, s.part, f"±{s.range:g} {s.unit}" if s.unit != "m/s²" else f"±{s.range / G_MPS2:g} g",
               f"{s.bits}-bit" + (f" (×{s.step})" if s.step > 1 else ""),
               "/".join(f"{x:g}" for x in s.offset), "/".join(f"{x:g}" for x in s.sensitivity),
               "/".join(f"{x:.4g}" for x in s.lsb),
               f"{lo.max():.4g}…{hi.min():.4g}")


def _cmd(args) -> int:
    from . import traces as _traces
    prof = get_profile(args.profile)
    print(f"{prof.name}: {prof.description}")
    head = ("sensor", "part", "range", "output", "offset (counts)", "sensitivity (counts/unit)",
            "LSB (unit)", "saturates at (unit)")
    rows = [head, *_profile_rows(prof)]
    w = [max(len(r[i]) for r in rows) for i in range(len(head))]
    for r in rows:
        print("  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip())
    for path in args.traces:
        tr = _traces.load(path)
        raw = to_counts(tr, prof)
        fr = saturation_fraction(raw)
        mv = saturation_fraction(raw, tr.movement) if tr.movement is not None else None
        line = f"{tr.name}: saturated samples " + ", ".join(f"{k} {100 * v:.2f} %" for k, v in fr.items())
        if mv is not None:
            line += " (movement: " + ", ".join(f"{k} {100 * v:.2f} %" for k, v in mv.items()) + ")"
        print(line)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("sensors", help="show a Shimmer sensor profile; saturation of traces under it",
                              description="Print a sensor profile's table and, for each TRACE, the fraction "
                                          "of samples that would saturate each sensor.")
    p.add_argument("--profile", default="shimmer2r", help=f"one of {', '.join(PROFILES)} (default shimmer2r)")
    p.add_argument("traces", nargs="*", metavar="TRACE", help="trace files (BROAD .hdf5/.mat)")
    p.set_defaults(func=_cmd)
