"""Environment maps: Radiance .hdr loading, the equirect convention and a procedural sky.

Equirect convention (shared by the IBL baker, the skybox and the path tracer)
-----------------------------------------------------------------------------
World space is glTF's: right-handed, +Y up, a default camera looks along -Z. An
equirect image of W x H texels has u = (column + 0.5) / W and v = (row + 0.5) / H, row 0
at the top of the image. A unit direction d = (x, y, z) maps to

    u = 0.5 + atan2(x, -z) / (2 pi)        v = acos(y) / pi

and back, with phi = 2 pi (u - 0.5) and theta = pi v,

    d = (sin(theta) sin(phi), cos(theta), -sin(theta) cos(phi)).

So v = 0 is straight up (+Y) and v = 1 straight down; the image centre (u = 0.5,
v = 0.5) is -Z, u = 0.75 is +X, u = 0.25 is -X, and the seam u = 0 = 1 is +Z. Seen from
inside, u grows to the viewer's right (the panorama is not mirrored).

Units
-----
Maps are linear scene-referred RGB (Rec.709 primaries) radiance in photometric units:
luminance(rgb) (Rec.709 weights) is the luminance in cd/m^2 (nits), consistent with
directional lights given in lux (KHR_lights_punctual): a white Lambertian surface under
E lux has a luminance of E / pi cd/m^2, and a map of constant radiance L gives E = pi L
lux on any plane. Captured .hdr files carry whatever scale their author chose; the
procedural sky is in absolute cd/m^2.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "LUMINANCE",
    "HDRLoadError",
    "SunLight",
    "direction_to_equirect",
    "environment_identity",
    "equirect_directions",
    "equirect_to_direction",
    "load_hdr",
    "procedural_sky",
]

# Rec.709 luminance weights, as in shaders/common/color.glsl
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
_XYZ_TO_REC709 = np.array(
    [
        [3.2404542, -1.5371385, -0.4985314],
        [-0.9692660, 1.8760108, 0.0415560],
        [0.0556434, -0.2040259, 1.0572252],
    ]
)


class HDRLoadError(ValueError):
    """A Radiance .hdr file that is missing or cannot be decoded; names the file."""


# -- loading ---------------------------------------------------------------------------

_RADIANCE_MAGIC = (b"#?RADIANCE", b"#?RGBE")


MAX_HDR_PIXELS = 256 * 1024 * 1024  # a 32k x 8k panorama fits, a hostile header does not
MIN_HDR_SIZE = (8, 4)  # an equirect smaller than this has no usable directions
# 10 digits a side already claim more than MAX_HDR_PIXELS; int() refuses past 4300
_RESOLUTION = re.compile(rb"^([-+])([XY]) (\d{1,10}) ([-+])([XY]) (\d{1,10})$")


def _hdr_resolution(path: Path) -> tuple[int, int]:
    """(width, height) from the header's resolution line, before any pixel is decoded."""
    with path.open("rb") as f:
        head = f.read(64 * 1024)
    end = head.find(b"\n\n")
    if end < 0:
        raise HDRLoadError(f"{path}: no end of the Radiance header")
    line = head[end + 2:].split(b"\n", 1)[0].strip()
    m = _RESOLUTION.match(line)
    if m is None or m.group(2) == m.group(5):
        raise HDRLoadError(f"{path}: no resolution line after the header "
                           f"(found {line[:40]!r})")
    first, second = int(m.group(3)), int(m.group(6))
    return (second, first) if m.group(2) == b"Y" else (first, second)


def _hdr_file(path: str | Path) -> Path:
    """``path`` where it names a regular file; HDRLoadError saying what it is otherwise
    (reading a device or a pipe would never end)."""
    path = Path(path)
    if str(path) in ("", "."):
        raise HDRLoadError("no HDR file named (an empty path)")
    if path.is_dir():
        raise HDRLoadError(f"{path}: is a folder, not an HDR file")
    if not path.exists():
        raise HDRLoadError(f"{path}: no such HDR file")
    if not path.is_file():
        raise HDRLoadError(f"{path}: not a regular file (a device, a pipe?), not an HDR file")
    return path


def load_hdr(path: str | Path) -> np.ndarray:
    """A Radiance .hdr (RGBE) image as float32 (H, W, 3) linear RGB radiance, row 0 at
    the top (for an equirect: +Y). Raises HDRLoadError (a ValueError) naming the file
    when it is missing, not RGBE, truncated or corrupt."""
    import cv2  # deferred: OpenCV takes ~90 ms to import and only loading needs it

    path = _hdr_file(path)
    with path.open("rb") as f:
        head = f.read(16)
    # OpenCV would happily decode a PNG or JPEG here; only RGBE data is radiance.
    if not head.startswith(_RADIANCE_MAGIC):
        raise HDRLoadError(f"{path}: not a Radiance .hdr file (no #?RADIANCE header)")
    width, height = _hdr_resolution(path)
    if width * height > MAX_HDR_PIXELS:
        raise HDRLoadError(f"{path}: the header claims {width}x{height} pixels; at most "
                           f"{MAX_HDR_PIXELS // 1_000_000} megapixels are read")
    if width < MIN_HDR_SIZE[0] or height < MIN_HDR_SIZE[1]:
        raise HDRLoadError(f"{path}: {width}x{height} is too small for an environment map "
                           f"(at least {MIN_HDR_SIZE[0]}x{MIN_HDR_SIZE[1]})")
    # OpenCV prints its own decode errors to stderr; ours below name the file instead
    logging = cv2.utils.logging
    level = logging.getLogLevel()
    logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    try:
        image = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)
    except cv2.error:
        image = None
    finally:
        logging.setLogLevel(level)
    if image is None or image.dtype != np.float32 or image.ndim != 3 or image.shape[2] != 3:
        raise HDRLoadError(f"{path}: corrupt or truncated Radiance .hdr data")
    rgb = np.ascontiguousarray(image[..., ::-1])  # OpenCV decodes to BGR
    if not np.isfinite(rgb).all():
        raise HDRLoadError(f"{path}: decoded radiance is not finite")
    return rgb


# -- the equirect convention -----------------------------------------------------------


def equirect_to_direction(u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
    """Unit directions (..., 3) of equirect coordinates u, v in [0, 1]."""
    u, v = np.broadcast_arrays(np.asarray(u, np.float64), np.asarray(v, np.float64))
    phi = 2.0 * np.pi * (u - 0.5)
    theta = np.pi * v
    s = np.sin(theta)
    return np.stack([s * np.sin(phi), np.cos(theta), -s * np.cos(phi)], axis=-1)


def direction_to_equirect(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of directions (..., 3); they need not be normalized."""
    d = np.asarray(d, np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def equirect_directions(width: int, height: int) -> np.ndarray:
    """The direction of every texel centre, (height, width, 3) float64."""
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    return equirect_to_direction(u[None, :], v[:, None])


# -- the procedural sky ----------------------------------------------------------------

# Illuminance of the sun above the atmosphere (the solar constant in photometric units).
SOLAR_ILLUMINANCE_LUX = 128_000.0
SUN_ANGULAR_RADIUS = 0.004_65  # radians (0.266 degrees)
# Wavelengths (micrometres) standing for the R, G and B channels in the sun's extinction.
_RGB_WAVELENGTHS = np.array([0.610, 0.550, 0.465])
# Below the horizon the view fades from the horizon sky into the ground over this angle
# (aerial perspective), so the map has no step that a filter would ring on.
_HORIZON_BLEND = math.radians(5.0)
# The sky fades out while the sun sinks from the horizon to this depression (civil
# twilight); Preetham's fit is undefined for a sun below the horizon.
_TWILIGHT = math.radians(6.0)
_MIN_TURBIDITY, _MAX_TURBIDITY = 1.7, 10.0
# The grid on which the sky's absolute level is calibrated (see procedural_sky).
_CALIBRATION_W, _CALIBRATION_H = 128, 64


@dataclass(frozen=True)
class SunLight:
    """The sun as a directional light, in the units of KHR_lights_punctual.

    ``direction`` is the unit vector the light travels along (from the sun down to the
    scene); ``illuminance`` is in lux on a surface facing the sun, after atmospheric
    extinction (0 when the sun is below the horizon); ``color`` is linear Rec.709 with
    luminance 1, so the light's RGB illuminance is ``color * illuminance``.
    """

    direction: np.ndarray
    illuminance: float
    color: np.ndarray
    angular_radius: float = SUN_ANGULAR_RADIUS

    @property
    def solid_angle(self) -> float:
        return 2.0 * math.pi * (1.0 - math.cos(self.angular_radius))

    @property
    def radiance(self) -> np.ndarray:
        """RGB radiance (cd/m^2) of the solar disk, for renderers that draw it."""
        return self.color * (self.illuminance / self.solid_angle)


def _perez(theta: np.ndarray, gamma: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Perez et al.'s luminance distribution; theta from the zenith, gamma from the sun."""
    a, b, cc, d, e = c
    cos_theta = np.maximum(np.cos(theta), 1e-3)  # the horizon itself: exp(b/0) -> 0
    gradation = 1.0 + a * np.exp(b / cos_theta)
    indicatrix = 1.0 + cc * np.exp(d * gamma) + e * np.cos(gamma) ** 2
    return gradation * indicatrix


def _preetham_coefficients(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Perez coefficients A..E for luminance Y and chromaticities x, y (Preetham 1999)."""
    lum = np.array(
        [0.17872 * t - 1.46303, -0.35540 * t + 0.42749, -0.02266 * t + 5.32505,
         0.12064 * t - 2.57705, -0.06696 * t + 0.37027]
    )
    cx = np.array(
        [-0.01925 * t - 0.25922, -0.06651 * t + 0.00081, -0.00041 * t + 0.21247,
         -0.06409 * t - 0.89887, -0.00325 * t + 0.04517]
    )
    cy = np.array(
        [-0.01669 * t - 0.26078, -0.09495 * t + 0.00921, -0.00792 * t + 0.21023,
         -0.04405 * t - 1.65369, -0.01092 * t + 0.05291]
    )
    return lum, cx, cy


def _preetham_zenith(t: float, theta_s: float) -> tuple[float, float, float]:
    """Zenith luminance (cd/m^2) and chromaticity x, y for sun zenith angle theta_s."""
    chi = (4.0 / 9.0 - t / 120.0) * (math.pi - 2.0 * theta_s)
    luminance = 1000.0 * ((4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192)
    th = np.array([theta_s**3, theta_s**2, theta_s, 1.0])
    tt = np.array([t * t, t, 1.0])
    mx = np.array(
        [[0.00166, -0.00375, 0.00209, 0.0],
         [-0.02903, 0.06377, -0.03202, 0.00394],
         [0.11693, -0.21196, 0.06052, 0.25886]]
    )
    my = np.array(
        [[0.00275, -0.00610, 0.00317, 0.0],
         [-0.04214, 0.08970, -0.04153, 0.00516],
         [0.15346, -0.26756, 0.06670, 0.26688]]
    )
    return luminance, float(tt @ mx @ th), float(tt @ my @ th)


def _sun_transmittance(t: float, zenith_angle: float) -> np.ndarray:
    """RGB transmittance of the atmosphere along the sun's path: Rayleigh scattering and
    Angstrom's aerosol law with Preetham's turbidity-to-beta relation (ozone neglected)."""
    z = math.degrees(zenith_angle)
    # Kasten & Young (1989) relative air mass, finite down to the horizon
    air_mass = 1.0 / (math.cos(zenith_angle) + 0.50572 * (96.07995 - z) ** -1.6364)
    beta = 0.04608 * t - 0.04586
    rayleigh = 0.008735 * _RGB_WAVELENGTHS**-4.08
    aerosol = beta * _RGB_WAVELENGTHS**-1.3
    return np.exp(-(rayleigh + aerosol) * air_mass)


def _xyy_to_rgb(x: np.ndarray, y: np.ndarray, lum: np.ndarray) -> np.ndarray:
    scale = lum / np.maximum(y, 1e-6)
    xyz = np.stack([x * scale, lum, np.maximum(1.0 - x - y, 0.0) * scale], axis=-1)
    # out-of-gamut chromaticities (a few percent at most, near the sun) clip to 0
    return np.maximum(xyz @ _XYZ_TO_REC709.T, 0.0)



def _row_solid_angles(width: int, height: int) -> np.ndarray:
    """Solid angle of one texel in each row of a width x height equirect."""
    edges = np.cos(np.pi * np.arange(height + 1) / height)
    return (2.0 * np.pi / width) * (edges[:-1] - edges[1:])


def _horizontal_irradiance(
    radiance: np.ndarray, dirs: np.ndarray, row_solid_angle: np.ndarray
) -> np.ndarray:
    """RGB irradiance on an upward-facing plane from the map's upper hemisphere."""
    cos_up = np.maximum(dirs[..., 1], 0.0)
    return np.einsum("hwc,hw,h->c", radiance, cos_up, row_solid_angle)


def _preetham_sky(
    dirs: np.ndarray, sun: np.ndarray, turbidity: float, theta_s: float
) -> np.ndarray:
    """Preetham RGB sky radiance for ``dirs``; directions below the horizon get the
    radiance of the horizon at their azimuth."""
    sky_theta = np.minimum(np.arccos(np.clip(dirs[..., 1], -1.0, 1.0)), math.pi / 2)
    sky_dirs = dirs.copy()
    sky_dirs[..., 1] = np.maximum(sky_dirs[..., 1], 0.0)
    sky_dirs /= np.maximum(np.linalg.norm(sky_dirs, axis=-1, keepdims=True), 1e-12)
    gamma = np.arccos(np.clip(sky_dirs @ sun, -1.0, 1.0))
    c_lum, c_x, c_y = _preetham_coefficients(turbidity)
    zenith_lum, zenith_x, zenith_y = _preetham_zenith(turbidity, theta_s)
    zero, ts = np.zeros(1), np.full(1, theta_s)
    lum = zenith_lum * _perez(sky_theta, gamma, c_lum) / _perez(zero, ts, c_lum)
    x = zenith_x * _perez(sky_theta, gamma, c_x) / _perez(zero, ts, c_x)
    y = zenith_y * _perez(sky_theta, gamma, c_y) / _perez(zero, ts, c_y)
    return _xyy_to_rgb(x, y, lum)


def procedural_sky(
    sun_direction: np.ndarray,
    *,
    turbidity: float = 3.0,
    width: int = 256,
    height: int = 128,
    ground_albedo: float = 0.3,
) -> tuple[np.ndarray, SunLight]:
    """A clear-sky daylight equirect (Preetham, Shirley & Smits 1999) and its sun.

    ``sun_direction`` is the direction the sunlight travels (from the sun down to the
    scene, like a directional light's); it need not be normalized. The map follows this
    module's equirect convention and holds float32 (height, width, 3) RGB radiance in
    cd/m^2 (luminance(rgb) is nits):

    - above the horizon, Preetham's sky: its angular distribution, colour and turbidity
      dependence, with its absolute level calibrated so that at turbidity 3 the sky
      gives the IES clear-sky horizontal illuminance, 0.8 + 15.5 sqrt(sin(elevation))
      klux (about 16 klux for a zenith sun); the bright aureole around the sun is sky
      and stays in the map;
    - below it, a Lambertian ground of ``ground_albedo`` lit by the sun and the sky,
      fading in from the horizon sky over 5 degrees (aerial perspective), so the map has
      no step at the horizon.

    The solar disk is *not* in the map: the returned ``SunLight`` (illuminance in lux
    after atmospheric extinction, about 95 000 lux for a zenith sun at turbidity 3) is
    meant for the renderer's directional light, so the sun is not counted twice. A sun
    below the horizon gives no direct light and a sky that fades out by 6 degrees of
    depression (Preetham's fit does not cover night).
    """
    if not _MIN_TURBIDITY <= turbidity <= _MAX_TURBIDITY:
        raise ValueError(
            f"turbidity {turbidity} outside Preetham's fitted range "
            f"[{_MIN_TURBIDITY}, {_MAX_TURBIDITY}]"
        )
    if width < 4 or height < 2:
        raise ValueError(f"sky map too small: {width}x{height}")
    if not 0.0 <= ground_albedo <= 1.0:
        raise ValueError(f"ground albedo {ground_albedo} outside [0, 1]")
    travel = np.asarray(sun_direction, np.float64).reshape(-1)
    norm = float(np.linalg.norm(travel)) if travel.shape == (3,) else 0.0
    if not norm > 1e-12 or not math.isfinite(norm):
        raise ValueError(f"sun_direction must be a non-zero 3-vector, got {sun_direction!r}")
    travel = travel / norm
    to_sun = -travel

    sun_zenith = math.acos(float(np.clip(to_sun[1], -1.0, 1.0)))
    elevation = math.pi / 2 - sun_zenith
    twilight = float(np.clip(1.0 + elevation / _TWILIGHT, 0.0, 1.0))
    # Preetham's fit needs the sun at or above the horizon; a lower sun dims the sky
    theta_s = min(sun_zenith, math.pi / 2 - 1e-3)
    model_sun = np.array([math.sin(theta_s), math.cos(theta_s), 0.0])
    horizontal = math.hypot(to_sun[0], to_sun[2])
    if horizontal > 1e-9:
        model_sun[0] = math.sin(theta_s) * to_sun[0] / horizontal
        model_sun[2] = math.sin(theta_s) * to_sun[2] / horizontal

    dirs = equirect_directions(width, height)
    theta = np.arccos(np.clip(dirs[..., 1], -1.0, 1.0))
    row_solid_angle = _row_solid_angles(width, height)
    # Preetham's zenith luminance grows like tan() for a high sun and puts 40 klux in the
    # sky of a zenith sun, several times what clear skies measure. Its distribution and
    # turbidity dependence are kept, and its level calibrated so that at turbidity 3 the
    # sky's horizontal illuminance is the IES clear-sky value 0.8 + 15.5 sqrt(sin(elev))
    # klux (IESNA Lighting Handbook): 16 klux beside a ~95 klux sun at the zenith.
    cal_dirs = equirect_directions(_CALIBRATION_W, _CALIBRATION_H)
    cal_sky = _preetham_sky(cal_dirs, model_sun, 3.0, theta_s)
    cal_rows = _row_solid_angles(_CALIBRATION_W, _CALIBRATION_H)
    preetham_lux = float(LUMINANCE @ _horizontal_irradiance(cal_sky, cal_dirs, cal_rows))
    ies_lux = 1000.0 * (0.8 + 15.5 * math.sqrt(max(math.sin(elevation), 0.0)))
    scale = twilight * ies_lux / preetham_lux
    sky = _preetham_sky(dirs, model_sun, turbidity, theta_s) * scale

    transmittance = _sun_transmittance(turbidity, theta_s)
    sun_illuminance = SOLAR_ILLUMINANCE_LUX * float(LUMINANCE @ transmittance)
    sun_color = transmittance / float(LUMINANCE @ transmittance)
    if elevation < 0.0:
        sun_illuminance = 0.0

    # The ground: Lambertian, lit by the sun and by the sky hemisphere above it.
    sky_irradiance = _horizontal_irradiance(sky, dirs, row_solid_angle)
    sun_irradiance = sun_color * sun_illuminance * max(math.cos(sun_zenith), 0.0)
    ground = ground_albedo / math.pi * (sky_irradiance + sun_irradiance)

    below = np.clip((theta - math.pi / 2) / _HORIZON_BLEND, 0.0, 1.0)
    blend = (below * below * (3.0 - 2.0 * below))[..., None]
    radiance = sky * (1.0 - blend) + ground * blend

    sun = SunLight(direction=travel, illuminance=sun_illuminance, color=sun_color)
    return radiance.astype(np.float32), sun


def environment_identity(env: str | Path | np.ndarray | None) -> str:
    """What names the light an environment gives, for a bake to record and a renderer to
    compare: ``none``, ``sky`` (the procedural sky follows the scene's sun, which the
    scene's content hash holds) or the SHA-256 of an .hdr file's bytes or of an equirect
    array's texels (a renamed file is the same light; an edited one is not)."""
    import hashlib

    if env is None or (isinstance(env, str) and env == "none"):
        return "none"
    if isinstance(env, np.ndarray):
        a = np.ascontiguousarray(env, np.float32)
        return "array:" + hashlib.sha256(repr(a.shape).encode() + a.tobytes()).hexdigest()
    if str(env) == "sky":
        return "sky"
    path = _hdr_file(env)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise HDRLoadError(f"{env}: cannot read the environment ({exc})") from None
    return "hdr:" + hashlib.sha256(data).hexdigest()
