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

"""Inference API for the ROS nodes: teach an object from a pointing image, find it in others.

Images are (H, W, 3) uint8 RGB of any size >= the 42 px receptive field (a 640x480 camera frame
is fine); pixels use the continuous convention of :mod:`pointing_teach.vision.scenes`, at which
(x, y) = (col + 0.5, row + 0.5) is the centre of a pixel. Maps (``attention``, ``modulation``,
``objectness``, ``response``) are at feature resolution (h, w) = (feature_size(H),
feature_size(W)); cell (i, j) is centred on pixel (4 j + 21, 4 i + 21), see
:func:`pointing_teach.vision.model.cell_centres`.

Objects must appear at the training scale (``PointingModel.scene.object_size_px``). Teach and
find combine ``PointingModel.views`` mirrored views of each image (:mod:`.views`); a taught
feature holds one vector per view and turn the rule teaches at, then the object's colour
histogram (:mod:`.colours`) and its pixels (:mod:`.patches`), which find weighs in by the weights
file's rule (:class:`~.views.FinderRule`). The layout depends on the weights file, and a library
record holds the fingerprint of the file that made it.
A :class:`PointingModel` holds no mutable state besides a cache of beam-kernel spectra per
image size (filled once, atomically): concurrent ``teach``/``find`` calls from several threads
are safe. Calls run under ``torch.inference_mode``; torch's thread count is left to the caller.
The backbone computes in bfloat16 where the CPU does so natively (``precision``, see
:func:`pointing_teach.vision.model.use_precision`). The network runs on the device :meth:`load`
was given (:mod:`.devices`); images go there and the answers come back as numpy arrays.
"""

import copy
from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np
import torch

from pointing_teach.vision.beams import circular_mean_deg
from pointing_teach.vision.colours import BINS as COLOUR_BINS
from pointing_teach.vision.data import to_tensor
from pointing_teach.vision.devices import model_device
from pointing_teach.vision.model import cell_centres, ModelConfig, RECEPTIVE_FIELD, STRIDE
from pointing_teach.vision import pointing_tests
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.views import check_views, find_views, teach_views
from pointing_teach.vision.weights_io import finder_rule, load_weights, scene_from_dict

CONFIDENCE_RADIUS_CELLS = 1.5
COLOUR_DIM = COLOUR_BINS ** 3


@dataclass(frozen=True)
class TeachResult:
    """What :meth:`PointingModel.teach` saw; maps are (h, w) float32 at feature resolution.

    ``confidence`` is the share of the attention x_o* within 1.5 cells (6 px) of ``pixel``;
    ``attention_elsewhere`` its share farther from ``pixel`` than half the largest trained
    object, off the object found: on another one the beam also crosses, when it is large;
    ``hand_distance`` how far ``pixel`` lies from ``hand_pixel`` (the hand as p_h places it);
    ``hand_score`` the hand-presence score (:mod:`.hand`), ``hand_seen`` whether it reaches the
    weights file's ``hand_threshold`` (always True for a file without one).
    """

    pixel: Tuple[float, float]
    confidence: float
    attention_elsewhere: float
    hand_distance: float
    hand_score: float
    hand_seen: bool
    # (views * turns * sizes * D + 64 + 3 S^2,) float32: f of each view and bank row,
    # colours, pixels
    feature: np.ndarray
    hand_pixel: Tuple[float, float]
    hand_angle_deg: float
    attention: np.ndarray  # x_o*, combined over the views
    modulation: np.ndarray  # x_m of the image itself (view 0)
    objectness: np.ndarray  # x_o of view 0

    def split(self, most_elsewhere: float) -> bool:
        """Whether more than ``most_elsewhere`` of the attention lies off the object found."""
        return pointing_tests.split(self.attention_elsewhere, most_elsewhere)

    def out_of_reach(self, reach_px: Sequence[float]) -> bool:
        """Whether the object lies out of ``reach_px`` (near, far) of the hand; never if empty."""
        return pointing_tests.out_of_reach(self.hand_distance, reach_px)


@dataclass(frozen=True)
class FindResult:
    """What :meth:`PointingModel.find` saw; ``response`` (h, w) is the cosine similarity to f.

    ``confidence`` is the calibrated presence score in [0, 1]; ``found`` is
    ``confidence >= threshold`` of the weights file.
    """

    pixel: Tuple[float, float]
    confidence: float
    found: bool
    response: np.ndarray


class ImageTooSmall(ValueError):
    """An image narrower or lower than the receptive field; the message names the minimum."""


def check_image(image_rgb: np.ndarray) -> None:
    """Raise ValueError unless the image is (H, W, 3) uint8 with H, W >= the receptive field."""
    if not isinstance(image_rgb, np.ndarray) or image_rgb.dtype != np.uint8 or \
            image_rgb.ndim != 3 or image_rgb.shape[2] != 3:
        raise ValueError('expected an (H, W, 3) uint8 RGB image, got %s %s' % (
            getattr(image_rgb, 'dtype', type(image_rgb)), getattr(image_rgb, 'shape', '')))
    if min(image_rgb.shape[:2]) < RECEPTIVE_FIELD:
        raise ImageTooSmall('image %dx%d is too small: the model needs at least %dx%d px (its '
                            'receptive field)' % (image_rgb.shape[1], image_rgb.shape[0],
                                                  RECEPTIVE_FIELD, RECEPTIVE_FIELD))


class PointingModel:
    """The shipped (or any saved) pointing model; see the module docstring."""

    def __init__(self, net: torch.nn.Module, info: Dict[str, object],
                 views: Optional[int] = None) -> None:
        """Wrap a loaded network and its weights-file info (use :meth:`load`).

        ``views`` overrides the file's; its threshold was calibrated for the file's views.
        ``precision`` ('float32' or 'bfloat16') is the backbone's arithmetic, as :meth:`load`
        chose it.
        """
        if net.config.head != 'pointing':
            raise ValueError('a %r baseline cannot teach or find objects' % net.config.head)
        self.net = net
        self.config: ModelConfig = net.config
        self.scene: SceneConfig = scene_from_dict(info['scene'])
        self.threshold = float(info['threshold'])
        # Absent from files older than the hand-presence test: then the test is off.
        hand_threshold = info.get('hand_threshold')
        self.hand_threshold = None if hand_threshold is None else float(hand_threshold)
        # The localizer's pointing tests (off where the file has none).
        self.max_attention_elsewhere, self.hand_reach_px = pointing_tests.limits(info)
        self.views = check_views(int(info['views']) if views is None else views)
        self.rule = finder_rule(info)
        self.precision = str(net.backbone.inference_dtype).replace('torch.', '')
        self.device = model_device(net)
        self.metrics = info.get('metrics', {})
        self.weights_sha256 = str(info['sha256'])
        self.network_dim = self.views * self.rule.bank_rows * int(net.feature_dim)
        self.patch_side = 2 * self.rule.patch_radius_px + 1
        self.feature_dim = self.network_dim + COLOUR_DIM + 3 * self.patch_side ** 2

    def with_views(self, views: int) -> 'PointingModel':
        """Return this model combining ``views`` mirrored views, on the same network (no copy).

        For a cheaper find where fewer views do (tracking); the threshold stays the one
        calibrated for the file's views. :meth:`feature_for_views` cuts a taught feature to it.
        """
        fewer = copy.copy(self)
        fewer.views = check_views(views)
        fewer.network_dim = fewer.views * self.rule.bank_rows * int(self.net.feature_dim)
        fewer.feature_dim = self.feature_dim - self.network_dim + fewer.network_dim
        return fewer

    def feature_for_views(self, feature: np.ndarray, views: int) -> np.ndarray:
        """Return a feature this model taught, cut to the first ``views`` of its views.

        The network part holds one vector per view and turn, view-major, view 0 the image
        itself: the first views are kept, the colours and the pixels follow unchanged.
        """
        feature = np.asarray(feature, dtype=np.float32)
        kept = check_views(views) * self.rule.bank_rows * int(self.net.feature_dim)
        return np.concatenate([feature[:kept], feature[self.network_dim:]])

    @classmethod
    def load(cls, path: Optional[str] = None, expected: Optional[ModelConfig] = None,
             views: Optional[int] = None, precision: str = 'auto',
             device: str = 'cpu', turns: Optional[int] = None) -> 'PointingModel':
        """Load ``path`` (None = the shipped weights) onto ``device`` (:mod:`.devices`).

        ``turns`` picks the file's rule for that many turns (None: its first). See
        :func:`weights_io.load_weights`.
        """
        return cls(*load_weights(path, expected, precision, device, turns), views=views)

    def teach(self, image_rgb: np.ndarray) -> TeachResult:
        """Find the object the hand points at; return its location and feature."""
        check_image(image_rgb)
        with torch.inference_mode():
            out = teach_views(self.net, to_tensor([image_rgb]).to(self.device), self.views,
                              self.rule)
            # Only what the answer holds comes back from the device (x_f stays there).
            out = {key: out[key][0].cpu() for key in (
                'attention', 'peak_xy', 'hand_xy', 'hand_peak', 'feature', 'colour', 'patch',
                'p_o', 'x_m', 'x_o')}
        attention = out['attention'].numpy()
        pixel = out['peak_xy'].numpy()
        xs, ys = (centres.numpy() for centres in cell_centres(*attention.shape))
        distance = np.hypot(xs[None, :] - pixel[0], ys[:, None] - pixel[1])
        near = distance <= CONFIDENCE_RADIUS_CELLS * STRIDE
        elsewhere = distance > self.scene.object_size_px[1] / 2
        hand = out['hand_xy'].numpy()
        hand_score = float(out['hand_peak'])
        return TeachResult(
            pixel=(float(pixel[0]), float(pixel[1])),
            confidence=float(np.clip(attention[near].sum(), 0.0, 1.0)),
            attention_elsewhere=float(np.clip(attention[elsewhere].sum(), 0.0, 1.0)),
            hand_distance=float(np.hypot(*(pixel - hand))),
            hand_score=hand_score,
            hand_seen=self.hand_threshold is None or hand_score >= self.hand_threshold,
            feature=torch.cat([out['feature'], out['colour'], out['patch'].flatten()]
                              ).numpy().astype(np.float32),
            hand_pixel=(float(hand[0]), float(hand[1])),
            hand_angle_deg=float(circular_mean_deg(out['p_o'].numpy())),
            attention=attention, modulation=out['x_m'].numpy(), objectness=out['x_o'].numpy())

    def find(self, image_rgb: np.ndarray, feature: np.ndarray) -> FindResult:
        """Locate the object of ``feature`` (D,) in ``image_rgb``; say whether it is there."""
        check_image(image_rgb)
        feature = np.asarray(feature, dtype=np.float32)
        if feature.shape != (self.feature_dim,):
            raise ValueError('expected a feature of shape (%d,), got %s'
                             % (self.feature_dim, feature.shape))
        side = self.patch_side
        network, colour, patch = torch.from_numpy(feature)[None].to(self.device).split(
            [self.network_dim, COLOUR_DIM, 3 * side ** 2], 1)
        taught = {'feature': network, 'colour': colour, 'patch': patch.view(1, 3, side, side)}
        with torch.inference_mode():
            out = find_views(self.net, to_tensor([image_rgb]).to(self.device), taught,
                             self.views, self.rule)
        pixel = out['peak_xy'][0].cpu().numpy()
        confidence = float(out['presence'][0])
        return FindResult(pixel=(float(pixel[0]), float(pixel[1])), confidence=confidence,
                          found=confidence >= self.threshold,
                          response=out['response'][0].cpu().numpy())
