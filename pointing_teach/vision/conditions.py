# Copyright 2026 The pointing_teach authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The robustness conditions of ``evaluate --robustness``: what a real table does to an object.

A person who teaches an object and puts it back turns it; the camera's height and the object's
distance change its size; daylight and auto-exposure change its light; a moving arm blurs it;
a cheap camera compresses and adds noise. Each :class:`Condition` is a fixed, seeded change of
the test pairs: of the search scene's target sprite (in an absent scene, of each object it
holds), of the exemplar's target, or of the whole search image, and optionally of the scene
geometry (the hand's distance). The transforms are plain functions of RGBA sprites
((H, W, 4) uint8, straight alpha) and RGB images ((H, W, 3) uint8); random draws come from the
stream :class:`~.scenes.SceneGenerator` gives the change, apart from the scene's own.

Geometric changes resample the sprite with premultiplied alpha (a straight-alpha resampling
darkens the edges towards the transparent pixels' colour) and crop it to its alpha box again,
as the assets are cropped, so a label box is still exactly the pasted sprite.
"""

import math
from dataclasses import dataclass, replace
from functools import partial
from typing import Callable, Optional, Sequence, Tuple

import cv2
import numpy as np

from pointing_teach.vision.scenes import resize_longer, SceneChange, SceneGenerator, SpriteChange

Gains = Tuple[float, float, float]


def premultiplied(rgba: np.ndarray) -> np.ndarray:
    """Return (H, W, 4) float32: the colours multiplied by alpha, alpha in [0, 255]."""
    values = rgba.astype(np.float32)
    values[:, :, :3] *= values[:, :, 3:] / 255.0
    return values


def straight(values: np.ndarray) -> np.ndarray:
    """Return (H, W, 4) uint8 from premultiplied float values, cropped to alpha >= 1."""
    alpha = np.clip(values[:, :, 3:], 0.0, 255.0)
    rgb = np.where(alpha > 0, values[:, :, :3] * 255.0 / np.maximum(alpha, 1e-6), 0.0)
    rgba = np.clip(np.dstack([rgb, alpha]) + 0.5, 0, 255).astype(np.uint8)
    rows, cols = np.nonzero(rgba[:, :, 3])
    if len(rows) == 0:
        return rgba
    return rgba[rows.min():rows.max() + 1, cols.min():cols.max() + 1]


def turned(rgba: np.ndarray, degrees: float) -> np.ndarray:
    """Return the sprite turned by ``degrees`` (positive: clockwise on screen), nothing clipped."""
    if degrees % 360.0 == 0.0:
        return rgba
    h, w = rgba.shape[:2]
    side = int(math.ceil(math.hypot(h, w))) + 2
    # cv2 puts pixel centres on integers and turns counter-clockwise for positive angles.
    matrix = cv2.getRotationMatrix2D(((w - 1) / 2.0, (h - 1) / 2.0), -degrees, 1.0)
    matrix[:, 2] += (side - w) / 2.0, (side - h) / 2.0
    values = cv2.warpAffine(premultiplied(rgba), matrix, (side, side), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
    return straight(values)


def rescaled(rgba: np.ndarray, factor: float) -> np.ndarray:
    """Return the sprite with its longer side ``factor`` times as long (at least 1 px)."""
    if factor == 1.0:
        return rgba
    size = max(1, int(round(max(rgba.shape[:2]) * factor)))
    return straight(resize_longer(premultiplied(rgba), size))


def relit(rgba: np.ndarray, gains: Gains) -> np.ndarray:
    """Return the sprite with its R, G and B multiplied by ``gains`` (light or white balance)."""
    rgb = rgba[:, :, :3].astype(np.float32) * np.asarray(gains, np.float32)
    return np.dstack([np.clip(rgb + 0.5, 0, 255).astype(np.uint8), rgba[:, :, 3]])


def contrasted(rgba: np.ndarray, factor: float) -> np.ndarray:
    """Return the sprite with its colours moved ``factor`` times as far from their mean."""
    alpha = rgba[:, :, 3:].astype(np.float32)
    rgb = rgba[:, :, :3].astype(np.float32)
    mean = (rgb * alpha).sum((0, 1)) / max(float(alpha.sum()), 1.0)
    changed = mean + (rgb - mean) * factor
    return np.dstack([np.clip(changed + 0.5, 0, 255).astype(np.uint8), rgba[:, :, 3]])


def blurred(rgba: np.ndarray, sigma_px: float) -> np.ndarray:
    """Return the sprite under a Gaussian blur of ``sigma_px``, its edge spread into the surface.

    The canvas grows by 3 sigma on each side first, so the sprite (and its box) grows by the
    visible part of the blur.
    """
    if sigma_px <= 0.0:
        return rgba
    pad = int(math.ceil(3.0 * sigma_px))
    values = cv2.copyMakeBorder(premultiplied(rgba), pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                                value=(0, 0, 0, 0))
    return straight(cv2.GaussianBlur(values, (0, 0), sigma_px))


def jpeg_compressed(image: np.ndarray, quality: int) -> np.ndarray:
    """Return the RGB image after a JPEG round trip at ``quality`` (OpenCV's 4:2:0 encoder)."""
    ok, data = cv2.imencode('.jpg', image[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError('OpenCV could not JPEG-encode a %s image' % (image.shape,))
    return np.ascontiguousarray(cv2.imdecode(data, cv2.IMREAD_COLOR)[:, :, ::-1])


def noisy(image: np.ndarray, rng: np.random.Generator, sigma: float) -> np.ndarray:
    """Return the RGB image with Gaussian sensor noise of ``sigma`` grey levels added."""
    return np.clip(image + rng.normal(0.0, sigma, image.shape) + 0.5, 0, 255).astype(np.uint8)


def fixed(transform: Callable[..., np.ndarray], *args: object) -> SpriteChange:
    """Return a change that applies ``transform(sprite, *args)`` and draws nothing at random."""
    def change(values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return transform(values, *args)
    return change


def turned_at_random(rgba: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Return the sprite turned by an angle drawn uniformly from [0, 360) degrees."""
    return turned(rgba, float(rng.uniform(0.0, 360.0)))


def everything_at_once(rgba: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Return the sprite rescaled, turned, relit and blurred, each by a random amount.

    Scale 0.7-1.4, any turn, brightness 0.7-1.3 and blur sigma 0-1.2 px, drawn uniformly.
    """
    scale, degrees, brightness, sigma = (rng.uniform(0.7, 1.4), rng.uniform(0.0, 360.0),
                                         rng.uniform(0.7, 1.3), rng.uniform(0.0, 1.2))
    rgba = turned(rescaled(rgba, float(scale)), float(degrees))
    return blurred(relit(rgba, (brightness,) * 3), float(sigma))


@dataclass(frozen=True)
class TrainingChanges:
    """Random changes between a training pair's exemplar and search (``train --changed-share``).

    The robustness conditions' transforms, drawn per object instead of fixed: each object of a
    search scene (the target, or in an absent scene each object it holds) is changed with
    probability ``share`` and otherwise left as drawn, so the unchanged scenes the paper's
    tables measure stay in the training mix. A changed object gets each of a rescale (a factor
    drawn log-uniformly in ``scale``), a turn (uniform in +-``turn_deg``), a new light
    (brightness in ``brightness``, contrast in ``contrast``, red and blue gains within
    +-``white_balance``) and a blur (sigma uniform in ``blur_px``), each with probability
    ``each``. ``exemplar_turned`` is the share of exemplars whose target is turned (any
    angle), so the localizer also sees objects that are not upright. Only target locations
    label the pairs, as before. Plain numbers, so a run's metrics record them.
    """

    share: float = 0.75
    each: float = 0.6
    scale: Tuple[float, float] = (0.6, 1.6)
    turn_deg: float = 180.0
    brightness: Tuple[float, float] = (0.6, 1.4)
    contrast: Tuple[float, float] = (0.6, 1.2)
    white_balance: float = 0.15
    blur_px: Tuple[float, float] = (0.0, 1.5)
    exemplar_turned: float = 0.25

    def __post_init__(self) -> None:
        """Refuse shares outside [0, 1]."""
        for name in ('share', 'each', 'exemplar_turned'):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError('%s must be in [0, 1], not %r' % (name, getattr(self, name)))

    def search_object(self, rgba: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return one search object, changed as the class says (or as drawn)."""
        if rng.uniform() >= self.share:
            return rgba
        if rng.uniform() < self.each:
            low, high = np.log(self.scale)
            rgba = rescaled(rgba, float(np.exp(rng.uniform(low, high))))
        if rng.uniform() < self.each:
            rgba = turned(rgba, float(rng.uniform(-self.turn_deg, self.turn_deg)))
        if rng.uniform() < self.each:
            brightness = rng.uniform(*self.brightness)
            red, blue = 1.0 + rng.uniform(-self.white_balance, self.white_balance, 2)
            rgba = contrasted(relit(rgba, (brightness * red, brightness, brightness * blue)),
                              float(rng.uniform(*self.contrast)))
        if rng.uniform() < self.each:
            rgba = blurred(rgba, float(rng.uniform(*self.blur_px)))
        return rgba

    def exemplar_object(self, rgba: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return the exemplar's target, turned in ``exemplar_turned`` of the pairs."""
        if rng.uniform() >= self.exemplar_turned:
            return rgba
        return turned_at_random(rgba, rng)

    def scene_change(self) -> SceneChange:
        """Return the :class:`~.scenes.SceneChange` that draws these changes."""
        return SceneChange(search_target=self.search_object,
                           exemplar_target=self.exemplar_object)


@dataclass(frozen=True)
class CameraChanges:
    """A webcam's light and sensor on a share of training images (``train --camera-share``).

    Each exemplar and each search image is, with probability ``share`` and on its own, seen as
    the realistic cell's camera sees its table: an exposure and a white balance drawn within
    +-``exposure_drift`` and +-``white_balance_drift``, vignetting up to ``vignetting`` about a
    centre anywhere in the image (the model's view is a crop of the frame), and sensor noise of
    ``noise_sigma`` grey levels plus up to ``shot_noise`` * sqrt(level). The defaults are the
    simulated realistic world's (``sim.world.Realism``), whose frames the shipped network never
    met in training.
    """

    share: float = 0.5
    exposure_drift: float = 0.3
    white_balance_drift: float = 0.1
    vignetting: float = 0.35
    noise_sigma: float = 2.0
    shot_noise: float = 0.3

    def __post_init__(self) -> None:
        """Refuse a share outside [0, 1]."""
        if not 0.0 <= self.share <= 1.0:
            raise ValueError('share must be in [0, 1], not %r' % self.share)

    def image(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return the (H, W, 3) uint8 RGB ``image`` as the camera records it (or as drawn)."""
        if rng.uniform() >= self.share:
            return image
        height, width = image.shape[:2]
        rows, columns = np.mgrid[0:height, 0:width].astype(np.float32)
        centre_row, centre_column = rng.uniform(0, height), rng.uniform(0, width)
        radius2 = ((rows - centre_row) ** 2 + (columns - centre_column) ** 2) / float(
            height ** 2 + width ** 2)  # the distance's square over the diagonal's
        falloff = 1.0 - rng.uniform(0.0, self.vignetting) * np.minimum(radius2, 1.0)
        balance = 1.0 + rng.uniform(-self.white_balance_drift, self.white_balance_drift, 3)
        exposure = 1.0 + rng.uniform(-self.exposure_drift, self.exposure_drift)
        level = image * (falloff[:, :, None] * (exposure * balance)).astype(np.float32)
        sigma = self.noise_sigma + rng.uniform(0.0, self.shot_noise) * np.sqrt(level)
        noise = rng.standard_normal(image.shape, dtype=np.float32)
        return np.clip(level + noise * sigma + 0.5, 0, 255).astype(np.uint8)


def scene_change(changes: Optional[TrainingChanges], camera: Optional[CameraChanges]
                 ) -> SceneChange:
    """Return the :class:`~.scenes.SceneChange` drawing both kinds of training change."""
    change = changes.scene_change() if changes is not None else SceneChange()
    if camera is None:
        return change
    return replace(change, exemplar_image=camera.image, search_image=camera.image)


@dataclass(frozen=True)
class Condition:
    """One row of the robustness table.

    ``change`` is what the generator draws differently; ``hand_extreme`` 0 or 1, if set, puts
    every fingertip at the nearest or the farthest end of the scene's fingertip-to-target
    range; ``absent`` says whether the row also measures the absent scenes under the same
    change (the light, blur and camera rows).
    """

    name: str
    label: str
    change: SceneChange = SceneChange()
    hand_extreme: Optional[int] = None
    absent: bool = False

    def generator(self, base: SceneGenerator) -> SceneGenerator:
        """Return ``base``, or a generator over its sprites with the hand at this extreme."""
        if self.hand_extreme is None:
            return base
        distance = base.config.hand_distance_px[self.hand_extreme]
        return base.variant(replace(base.config, hand_distance_px=(distance, distance)),
                            base.recolouring)


def _search(name: str, label: str, change: SpriteChange, absent: bool = False) -> Condition:
    """Return a condition that changes the search scene's target sprite."""
    return Condition(name, label, SceneChange(search_target=change), absent=absent)


def conditions() -> Sequence[Condition]:
    """Return the fixed robustness conditions, in the table's order (issue 16)."""
    rows = [Condition('unchanged', 'unchanged (turned 0 deg)', absent=True)]
    rows += [_search('turned_%d' % d, 'turned %d deg' % d, fixed(turned, float(d)))
             for d in (15, 30, 45, 90, 135, 180)]
    rows += [_search('scaled_%g' % f, 'scaled x%g' % f, fixed(rescaled, f))
             for f in (0.6, 0.8, 1.25, 1.6)]
    rows += [_search('brightness_%g' % b, 'brightness x%g' % b, fixed(relit, (b, b, b)), True)
             for b in (0.6, 1.4)]
    rows += [_search('contrast_0.6', 'contrast x0.6', fixed(contrasted, 0.6), True),
             _search('white_balance', 'white balance R x1.15, B x0.85',
                     fixed(relit, (1.15, 1.0, 0.85)), True),
             _search('blur_1.5', 'Gaussian blur sigma 1.5 px', fixed(blurred, 1.5), True),
             Condition('jpeg_30', 'JPEG quality 30 (whole image)',
                       SceneChange(search_image=fixed(jpeg_compressed, 30)), absent=True),
             Condition('noise_6', 'sensor noise sigma 6 (whole image)',
                       SceneChange(search_image=partial(noisy, sigma=6.0)), absent=True),
             _search('everything', 'all at once: any turn, x0.7-1.4, light x0.7-1.3, '
                     'blur 0-1.2 px', everything_at_once, True),
             Condition('exemplar_turned', "exemplar's object at any turn",
                       SceneChange(exemplar_target=turned_at_random))]
    rows += [Condition('hand_%s_turned' % end, 'hand at its %s, search at any turn' % end,
                       SceneChange(search_target=turned_at_random), hand_extreme=extreme)
             for extreme, end in enumerate(('nearest', 'farthest'))]
    return rows
