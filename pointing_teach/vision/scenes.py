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

"""Synthetic pointing scenes: a hand points at a target among distractors; a search scene follows.

Conventions used throughout :mod:`pointing_teach.vision`:

- Image coordinates: x to the right, y down, continuous, in pixels; (0, 0) is the top-left
  corner of the top-left pixel, so pixel (column c, row r) covers [c, c+1) x [r, r+1) and its
  centre is (c + 0.5, r + 0.5).
- Angles in degrees from the +x axis; positive angles turn from +x towards +y, i.e. clockwise
  on the screen: 0 points right, 90 down, 180 left, -90 (= 270) up.
- Boxes are (x0, y0, x1, y1) in the same coordinates.

A :class:`ScenePair` is an exemplar (the hand points at the target; the distractors lie outside a
cone around the pointing ray) and a search scene (the target, or not, among new distractors at new
positions; no hand). Scene ``index`` of a generator seed is drawn from its own random stream, so
any sample is regenerated identically on any machine without generating the ones before it.
"""

import math
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from pointing_teach.vision.assets import HandSprite, identity_key, Sprite

Box = Tuple[float, float, float, float]
Point = Tuple[float, float]
Look = Tuple[float, float, float]  # (hue turn in degrees, saturation factor, value factor)
# A change of a sprite (H, W, 4) or an image (H, W, 3), uint8, drawing from its own stream.
SpriteChange = Callable[[np.ndarray, np.random.Generator], np.ndarray]
# Scene changes draw from the pair's stream [seed, index, CHANGE_STREAM], apart from the scene's,
# so a change alters what it changes and the scene's other draws only through the sprite's size.
CHANGE_STREAM = 1


@dataclass(frozen=True)
class SceneConfig:
    """Scene geometry; the model is trained at this scale, so a camera must render at it too.

    Sizes are the longer side of a sprite in pixels; ranges are inclusive (low, high).
    ``margin_px`` keeps object centres where the feature map's cell centres reach (the first and
    last cell centres lie 21 px inside the border for the backbone of Fig. 2).
    """

    image_size: Tuple[int, int] = (158, 158)  # (width, height)
    object_size_px: Tuple[int, int] = (22, 30)
    hand_size_px: Tuple[int, int] = (28, 34)
    hand_distance_px: Tuple[float, float] = (24.0, 64.0)  # fingertip to target centre
    distractors: Tuple[int, int] = (1, 3)
    search_distractors: Tuple[int, int] = (1, 3)
    margin_px: float = 22.0
    gap_px: float = 3.0  # free space between any two boxes
    cone_half_angle_deg: float = 25.0  # no distractor centre this close to the pointing ray
    attempts: int = 200

    @property
    def object_size_ratio(self) -> float:
        """The largest ratio between one object's sizes in an exemplar and its search scene."""
        return self.object_size_px[1] / self.object_size_px[0]


@dataclass(frozen=True)
class Recolouring:
    """Random sprite colours for training scenes, beyond the paper (docs/vision.md).

    Each sprite of a pair gets its own look: a hue turn drawn uniformly in +-``object_hue_deg``
    (objects) or +-``hand_hue_deg`` (hands), and saturation and value factors drawn uniformly
    in [1 - ``scale``, 1 + ``scale``]; the target keeps its look in both images, so it stays
    the same object. A generator without one draws no looks: its scenes, the fixed test sets
    among them, do not depend on this class.
    """

    object_hue_deg: float = 45.0
    hand_hue_deg: float = 15.0
    scale: float = 0.25

    def draw(self, rng: np.random.Generator, hue_deg: float) -> Look:
        """Draw one look with hue turns up to ``hue_deg``."""
        low, high = 1.0 - self.scale, 1.0 + self.scale
        return (float(rng.uniform(-hue_deg, hue_deg)), float(rng.uniform(low, high)),
                float(rng.uniform(low, high)))


def recolour(rgba: np.ndarray, look: Optional[Look]) -> np.ndarray:
    """Return (H, W, 4) uint8 ``rgba`` with its hue turned and saturation and value scaled.

    None leaves the sprite as it is; alpha is never changed.
    """
    if look is None:
        return rgba
    turn, saturation, value = look
    hsv = cv2.cvtColor(rgba[:, :, :3].astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    hsv[:, :, 0] = (hsv[:, :, 0] + turn) % 360.0  # float HSV hue is in degrees
    hsv[:, :, 1] = np.clip(hsv[:, :, 1] * saturation, 0.0, 1.0)
    hsv[:, :, 2] = np.clip(hsv[:, :, 2] * value, 0.0, 1.0)
    rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB) * 255.0 + 0.5
    return np.dstack([np.clip(rgb, 0, 255).astype(np.uint8), rgba[:, :, 3]])


@dataclass(frozen=True)
class SceneChange:
    """What a pair draws differently from the fixed scenes (``evaluate --robustness``).

    ``search_target`` changes the search scene's target sprite (in an absent scene, each object
    it holds instead), ``exemplar_target`` the exemplar's target sprite, ``search_image`` and
    ``exemplar_image`` the whole images once drawn. The default changes nothing.
    """

    search_target: Optional[SpriteChange] = None
    exemplar_target: Optional[SpriteChange] = None
    search_image: Optional[SpriteChange] = None
    exemplar_image: Optional[SpriteChange] = None


def changed(change: Optional[SpriteChange], values: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """Return ``change(values, rng)``, or ``values`` where there is no change."""
    return values if change is None else change(values, rng)


@dataclass
class ScenePair:
    """One training or test sample; images are (H, W, 3) uint8 RGB.

    ``search_xy``/``search_box`` are None when ``present`` is False (the target is absent).
    """

    exemplar: np.ndarray
    search: np.ndarray
    target_xy: Point
    target_box: Box
    search_xy: Optional[Point]
    search_box: Optional[Box]
    present: bool
    fingertip_xy: Point
    pointing_deg: float
    hand_box: Box
    target_name: str
    search_names: Tuple[str, ...]  # every object in the search scene, the target first if there


def resize_longer(rgba: np.ndarray, size_px: int) -> np.ndarray:
    """Resize (H, W, 4) so that its longer side is ``size_px``, keeping the aspect ratio."""
    h, w = rgba.shape[:2]
    scale = size_px / max(h, w)
    shape = (max(1, round(w * scale)), max(1, round(h * scale)))
    return cv2.resize(rgba, shape, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)


def paste_sprite(canvas_rgb: np.ndarray, sprite_rgba: np.ndarray, centre_xy: Point,
                 size_px: Optional[int] = None) -> Box:
    """Alpha-composite a sprite onto ``canvas_rgb`` (H, W, 3) uint8 in place; return its box.

    The sprite is resized to ``size_px`` (longer side) unless that is None, placed with its
    centre at ``centre_xy`` (rounded to whole pixels) and clipped at the canvas border. The box
    is the sprite's full extent, clipping ignored.
    """
    sprite = sprite_rgba if size_px is None else resize_longer(sprite_rgba, size_px)
    h, w = sprite.shape[:2]
    x0, y0 = int(round(centre_xy[0] - w / 2)), int(round(centre_xy[1] - h / 2))
    cx0, cy0 = max(x0, 0), max(y0, 0)
    cx1, cy1 = min(x0 + w, canvas_rgb.shape[1]), min(y0 + h, canvas_rgb.shape[0])
    if cx1 > cx0 and cy1 > cy0:
        part = sprite[cy0 - y0:cy1 - y0, cx0 - x0:cx1 - x0].astype(np.float32)
        alpha = part[:, :, 3:] / 255.0
        region = canvas_rgb[cy0:cy1, cx0:cx1].astype(np.float32)
        canvas_rgb[cy0:cy1, cx0:cx1] = (part[:, :, :3] * alpha + region * (1 - alpha) + 0.5
                                        ).astype(np.uint8)
    return (float(x0), float(y0), float(x0 + w), float(y0 + h))


def unit(angle_deg: float) -> np.ndarray:
    """Return the unit vector (x, y) of an angle in the module's convention."""
    a = math.radians(angle_deg)
    return np.array([math.cos(a), math.sin(a)])


def fingertip(rgba: np.ndarray, direction_deg: float) -> np.ndarray:
    """Locate the tip (x, y) of an unrotated hand finger: its extreme opaque pixels on the ray."""
    ys, xs = np.nonzero(rgba[:, :, 3] > 127)
    points = np.stack([xs + 0.5, ys + 0.5], axis=1)
    reach = points @ unit(direction_deg)
    return points[reach >= reach.max() - 1.5].mean(axis=0)


def rotated_hand_with_tip(hand: HandSprite, pointing_deg: float,
                          size_px: int) -> Tuple[np.ndarray, np.ndarray]:
    """Return (rgba, fingertip_xy): the hand at ``size_px`` turned to point along ``pointing_deg``.

    The canvas grows so that nothing is clipped; ``fingertip_xy`` is in that image's pixels.
    """
    rgba = resize_longer(hand.rgba, size_px)
    h, w = rgba.shape[:2]
    side = int(math.ceil(math.hypot(h, w))) + 2
    centre = np.array([side / 2, side / 2])
    # cv2 turns counter-clockwise on the screen for positive angles: ours turn clockwise.
    turn = pointing_deg - hand.direction_deg
    matrix = cv2.getRotationMatrix2D((w / 2, h / 2), -turn, 1.0)
    matrix[:, 2] += centre - np.array([w / 2, h / 2])
    rotated = cv2.warpAffine(rgba, matrix, (side, side), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
    tip = matrix[:, :2] @ fingertip(rgba, hand.direction_deg) + matrix[:, 2]
    return rotated, tip


def rotated_hand(hand: HandSprite, pointing_deg: float, size_px: int) -> np.ndarray:
    """Return the hand as (S, S, 4) RGBA at ``size_px``, its fingertip along ``pointing_deg``."""
    return rotated_hand_with_tip(hand, pointing_deg, size_px)[0]


def backdrop(rng: np.random.Generator, size: Tuple[int, int]) -> np.ndarray:
    """Return a (H, W, 3) uint8 backdrop: a two-colour gradient, soft texture and pixel noise."""
    w, h = size
    colours = rng.uniform(0, 255, size=(2, 3))
    direction = unit(rng.uniform(0, 360))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = (xx * direction[0] + yy * direction[1]) / max(w, h)
    ramp = (ramp - ramp.min()) / max(float(np.ptp(ramp)), 1e-6) * rng.uniform(0, 1)
    image = colours[0] + ramp[:, :, None] * (colours[1] - colours[0])
    coarse = rng.normal(0, rng.uniform(0, 30), size=(6, 6, 3)).astype(np.float32)
    image += cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
    image += rng.normal(0, rng.uniform(0, 10), size=(h, w, 3))
    return np.clip(image, 0, 255).astype(np.uint8)


def photo_backdrop(rng: np.random.Generator, photos: Sequence[np.ndarray],
                   size: Tuple[int, int]) -> np.ndarray:
    """Return a (H, W, 3) uint8 backdrop cut from one of ``photos`` (RGB, any size).

    A square-ish window of a random size (a quarter to all of the photo's shorter side, or of
    the scene's longer side where the photo is smaller) at a random place, tiled where it is
    larger than the photo, mirrored half the time, then resized to ``size`` (width, height):
    a photo of the user's table gives many tables at several scales.
    """
    w, h = size
    photo = photos[int(rng.integers(len(photos)))]
    side = rng.uniform(0.25, 1.0) * max(min(photo.shape[:2]), max(w, h))
    crop_w = max(1, int(round(side * w / max(w, h))))
    crop_h = max(1, int(round(side * h / max(w, h))))
    tiles = (-(-crop_h // photo.shape[0]), -(-crop_w // photo.shape[1]), 1)
    tiled = np.tile(photo, tiles) if max(tiles) > 1 else photo
    y0 = int(rng.integers(tiled.shape[0] - crop_h + 1))
    x0 = int(rng.integers(tiled.shape[1] - crop_w + 1))
    crop = tiled[y0:y0 + crop_h, x0:x0 + crop_w]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return cv2.resize(np.ascontiguousarray(crop), (w, h), interpolation=cv2.INTER_AREA
                      if crop_w > w else cv2.INTER_LINEAR)


def boxes_clear(box: Box, others: Sequence[Box], gap: float) -> bool:
    """Whether ``box`` keeps at least ``gap`` pixels from every box in ``others``."""
    return all(box[0] >= o[2] + gap or o[0] >= box[2] + gap or
               box[1] >= o[3] + gap or o[1] >= box[3] + gap for o in others)


def centred_box(centre: Point, shape: Tuple[int, int]) -> Box:
    """Return the box :func:`paste_sprite` gives a sprite of ``shape`` (h, w) at ``centre``."""
    h, w = shape
    x0, y0 = round(centre[0] - w / 2), round(centre[1] - h / 2)
    return (float(x0), float(y0), float(x0 + w), float(y0 + h))


def box_centre(box: Box) -> Point:
    """Return the centre of a box."""
    return ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)


class SceneGenerator:
    """Deterministic pointing scenes from object and hand sprites (see the module docstring)."""

    def __init__(self, objects: Sequence[Sprite], hands: Sequence[HandSprite],
                 config: SceneConfig = SceneConfig(),
                 recolouring: Optional[Recolouring] = None,
                 backdrops: Sequence[np.ndarray] = ()) -> None:
        """Keep the sprites; at least two objects (a target and a distractor) are needed.

        ``backdrops`` are photos (H, W, 3) uint8 RGB the scenes are laid on
        (:func:`photo_backdrop`); without any, each scene draws its own (:func:`backdrop`).
        """
        if len(objects) < 2 or not hands:
            raise ValueError('a scene needs at least two object sprites and one hand sprite')
        self.objects = list(objects)
        self.hands = list(hands)
        self.config = config
        self.recolouring = recolouring
        self.backdrops = list(backdrops)
        self.identities = [identity_key(s.name) for s in self.objects]

    def variant(self, config: SceneConfig,
                recolouring: Optional[Recolouring]) -> 'SceneGenerator':
        """Return a generator over the same sprites and photos with another scene and looks."""
        return SceneGenerator(self.objects, self.hands, config, recolouring, self.backdrops)

    def draw_backdrop(self, rng: np.random.Generator) -> np.ndarray:
        """Draw the table of a scene: a photo's crop, or a synthetic backdrop without photos."""
        if self.backdrops:
            return photo_backdrop(rng, self.backdrops, self.config.image_size)
        return backdrop(rng, self.config.image_size)

    def draw_look(self, rng: np.random.Generator, hand: bool = False) -> Optional[Look]:
        """Draw a sprite's look, or None (and nothing from ``rng``) without recolouring."""
        if self.recolouring is None:
            return None
        r = self.recolouring
        return r.draw(rng, r.hand_hue_deg if hand else r.object_hue_deg)

    def pick_objects(self, rng: np.random.Generator, count: int,
                     exclude: str) -> List[Tuple[int, np.ndarray, Optional[Look]]]:
        """Return ``count`` (index, resized rgba, look) objects whose identity isn't ``exclude``.

        The rgba is recoloured with the look already.
        """
        chosen = []
        while len(chosen) < count:
            index = int(rng.integers(len(self.objects)))
            if self.identities[index] != exclude:
                size = int(rng.integers(self.config.object_size_px[0],
                                        self.config.object_size_px[1] + 1))
                look = self.draw_look(rng)
                chosen.append((index, recolour(resize_longer(self.objects[index].rgba, size),
                                               look), look))
        return chosen

    def free_centre(self, rng: np.random.Generator, shape: Tuple[int, int], taken: List[Box],
                    allowed: Callable[[Point], bool] = lambda centre: True) -> Optional[Box]:
        """Return a box for a sprite of ``shape`` clear of ``taken``, or None after many tries."""
        c = self.config
        w, h = c.image_size
        for _ in range(c.attempts):
            centre = (rng.uniform(c.margin_px, w - c.margin_px),
                      rng.uniform(c.margin_px, h - c.margin_px))
            box = centred_box(centre, shape)
            if boxes_clear(box, taken, c.gap_px) and allowed(box_centre(box)):
                return box
        return None

    def place_hand(self, rng: np.random.Generator, target_box: Box,
                   scale: float = 1.0) -> Optional[Tuple]:
        """Return (rgba, centre, box, fingertip, angle) of a hand pointing at the target, or None.

        The fingertip lies ``hand_distance_px`` from the target centre, back along the pointing
        direction; the whole hand stays inside the image and clear of the target. ``scale``
        multiplies the hand's size and distance (where the image's scale is not the config's).
        """
        c = self.config
        w, h = c.image_size
        hand = self.hands[int(rng.integers(len(self.hands)))]
        size = max(1, int(round(int(rng.integers(c.hand_size_px[0], c.hand_size_px[1] + 1))
                                * scale)))
        look = self.draw_look(rng, hand=True)
        target = np.array(box_centre(target_box))
        for _ in range(c.attempts):
            angle = float(rng.uniform(-180, 180))
            tip_xy = target - unit(angle) * rng.uniform(*c.hand_distance_px) * scale
            if not (0 <= tip_xy[0] <= w and 0 <= tip_xy[1] <= h):
                continue  # cheap rejection before rotating the sprite
            rgba, tip = rotated_hand_with_tip(hand, angle, size)
            centre = tip_xy - tip + np.array(rgba.shape[1::-1]) / 2
            ys, xs = np.nonzero(rgba[:, :, 3] > 0)
            origin = np.round(centre - np.array(rgba.shape[1::-1]) / 2)
            box = (origin[0] + xs.min(), origin[1] + ys.min(),
                   origin[0] + xs.max() + 1, origin[1] + ys.max() + 1)
            inside = box[0] >= 0 and box[1] >= 0 and box[2] <= w and box[3] <= h
            if inside and boxes_clear(box, [target_box], c.gap_px):
                return (recolour(rgba, look), (float(centre[0]), float(centre[1])), box, tip_xy,
                        angle)
        return None

    def off_cone(self, tip_xy: np.ndarray, angle: float) -> Callable[[Point], bool]:
        """Return a test: whether a centre lies outside the cone around the pointing ray."""
        cosine = math.cos(math.radians(self.config.cone_half_angle_deg))
        ray = unit(angle)

        def allowed(centre: Point) -> bool:
            offset = np.array(centre) - tip_xy
            return float(offset @ ray) < cosine * float(np.linalg.norm(offset))
        return allowed

    def exemplar(self, rng: np.random.Generator, change: SceneChange = SceneChange(),
                 change_rng: Optional[np.random.Generator] = None) -> Optional[Tuple]:
        """Draw an exemplar, or None if the objects did not fit.

        Returns (image, target index, target look, target box, fingertip, angle, hand box).
        """
        c = self.config
        image = self.draw_backdrop(rng)
        target_index, target_rgba, target_look = self.pick_objects(rng, 1, exclude='')[0]
        target_rgba = changed(change.exemplar_target, target_rgba, change_rng)
        target_box = self.free_centre(rng, target_rgba.shape[:2], [])
        placed = None if target_box is None else self.place_hand(rng, target_box)
        if placed is None:
            return None
        hand_rgba, hand_centre, hand_box, tip_xy, angle = placed
        taken = [target_box, hand_box]
        count = int(rng.integers(c.distractors[0], c.distractors[1] + 1))
        for _, rgba, _ in self.pick_objects(rng, count, self.identities[target_index]):
            box = self.free_centre(rng, rgba.shape[:2], taken, self.off_cone(tip_xy, angle))
            if box is None:
                return None
            taken.append(box)
            paste_sprite(image, rgba, box_centre(box))
        paste_sprite(image, target_rgba, box_centre(target_box))
        paste_sprite(image, hand_rgba, hand_centre)
        image = changed(change.exemplar_image, image, change_rng)
        return image, target_index, target_look, target_box, tip_xy, angle, hand_box

    def search(self, rng: np.random.Generator, target_index: int, target_look: Optional[Look],
               present: bool, change: SceneChange = SceneChange(),
               change_rng: Optional[np.random.Generator] = None
               ) -> Optional[Tuple[np.ndarray, Optional[Box], Tuple[str, ...]]]:
        """Draw a search scene: (image, target box or None, object names), or None.

        None means the objects did not fit.
        """
        c = self.config
        image = self.draw_backdrop(rng)
        taken: List[Box] = []
        target_box = None
        names = [self.objects[target_index].name] if present else []
        if present:
            size = int(rng.integers(c.object_size_px[0], c.object_size_px[1] + 1))
            rgba = recolour(resize_longer(self.objects[target_index].rgba, size), target_look)
            rgba = changed(change.search_target, rgba, change_rng)
            target_box = self.free_centre(rng, rgba.shape[:2], taken)
            if target_box is None:
                return None
            taken.append(target_box)
            paste_sprite(image, rgba, box_centre(target_box))
        count = int(rng.integers(c.search_distractors[0], c.search_distractors[1] + 1))
        for index, rgba, _ in self.pick_objects(rng, count, self.identities[target_index]):
            if not present:
                rgba = changed(change.search_target, rgba, change_rng)
            box = self.free_centre(rng, rgba.shape[:2], taken)
            if box is None:
                return None
            taken.append(box)
            paste_sprite(image, rgba, box_centre(box))
            names.append(self.objects[index].name)
        return changed(change.search_image, image, change_rng), target_box, tuple(names)

    def pair(self, seed: int, index: int, present: bool = True,
             change: SceneChange = SceneChange()) -> ScenePair:
        """Return pair ``index`` of stream ``seed``; ``present`` puts the target in the search.

        ``change`` alters the pair as :class:`SceneChange` says, drawing from its own stream.
        """
        rng = np.random.default_rng([seed, index])
        change_rng = np.random.default_rng([seed, index, CHANGE_STREAM])
        # A crowded draw is redrawn from the same stream: still deterministic.
        for _ in range(self.config.attempts):
            drawn = self.exemplar(rng, change, change_rng)
            if drawn is None:
                continue
            image, target_index, target_look, target_box, tip_xy, angle, hand_box = drawn
            found = self.search(rng, target_index, target_look, present, change, change_rng)
            if found is not None:
                break
        else:
            raise ValueError('scene config %s leaves no room for the objects and the hand'
                             % (self.config,))
        search_image, search_box, search_names = found
        return ScenePair(image, search_image, box_centre(target_box), target_box,
                         None if search_box is None else box_centre(search_box), search_box,
                         present, (float(tip_xy[0]), float(tip_xy[1])), angle, hand_box,
                         self.objects[target_index].name, search_names)
