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

"""The simulated cell's world: emoji objects on a table, a pointing hand, a suction cup.

Objects lie at known robot-frame positions (mm) inside a reachable rectangle of the table and are
seen by a :class:`~pointing_teach.sim.camera.VirtualCamera`. Two worlds:

- the ideal one (``realism=None``): objects upright at the scale the vision model was trained at
  (``SceneConfig.object_size_px``), with the vision package's own sprites, pasting, hand rotation,
  backdrop and hand placement, so a simulated image looks like a training scene; one light.
- the realistic one (a :class:`Realism`): objects of a physical size in mm lying at a random yaw,
  drawn through the camera's local perspective (a tilted camera foreshortens them), the hand
  scaled to them, its soft shadow on the table, the lens's distortion, a light that drifts from
  scene to scene, vignetting, sensor noise and optionally MJPEG compression
  (:mod:`pointing_teach.sim.optics`). Layout geometry stays in ideal pinhole pixels; the frame
  and every pixel the world reports (``true_pixel``, ``hand``) are the lens's.

The chessboard of :mod:`pointing_teach.robot.calibration` can be laid on the table at its
calibration pose, or held at one of a seeded set of placements across the view
(:meth:`SimWorld.move_board`) for intrinsics calibration.

The arm is coupled through two calls, so the world never imports the emulator: wire
``on_suction_change`` to the arm's suction hook (it has the emulator's listener signature) and give
the tool pose with ``set_tool_pose`` or a ``tool_pose_source`` polled at each render. When the cup
switches on near the table over an object, that object is attached; it keeps its offset from the
cup while attached and drops where it is when the cup releases. Heights are ignored when drawing:
a lifted object is drawn where its table projection is.

Thread-safe: the arm's thread and the camera's may call in at the same time.
"""

import dataclasses
import math
import threading
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import cv2
import numpy as np

from pointing_teach.robot.calibration import apply_homography, BoardPose, BoardSpec
from pointing_teach.sim.camera import (board_placements, board_view, BoardPlacement, sheet_view,
                                       VirtualCamera)
from pointing_teach.sim.optics import expose, gain_map, Lens, Light, NoiseBank, Sensor
from pointing_teach.vision import assets, scenes
from pointing_teach.vision.assets import HandSprite, Sprite
from pointing_teach.vision.scenes import SceneConfig

Pose = Tuple[float, float, float, float]  # x, y, z mm and r degrees, as the Magician reports it
Choice = Union[None, int, str, np.random.Generator]

_TOOL_MARKER_RADIUS_PX = 4
# Board placements cycled by move_board: enough views for a good intrinsics calibration.
BOARD_PLACEMENTS = 15


@dataclasses.dataclass(frozen=True)
class Realism:
    """What the realistic world adds to the ideal one (the camera's lens is on the camera).

    ``object_size_mm``: range of the objects' longer side; ``exposure_drift`` and
    ``white_balance_drift``: the light's change between scenes (factors within +-); ``vignetting``,
    ``shot_noise`` and ``jpeg_quality``: see :class:`~pointing_teach.sim.optics.Sensor`;
    ``shadow``: how much light the hand's shadow takes (0..1); ``shadow_offset_px`` how far from
    the hand it falls, at the hand's scale of the ideal world.
    """

    object_size_mm: Tuple[float, float] = (25.0, 40.0)
    exposure_drift: float = 0.3
    white_balance_drift: float = 0.1
    vignetting: float = 0.35
    shot_noise: float = 0.3
    jpeg_quality: int = 0
    shadow: float = 0.35
    shadow_offset_px: Tuple[float, float] = (6.0, 9.0)

    def __post_init__(self) -> None:
        """Refuse sizes and drifts no scene has."""
        low, high = self.object_size_mm
        if not 0 < low <= high:
            raise ValueError('object_size_mm must be 0 < low <= high, not %r'
                             % (self.object_size_mm,))
        if not (0 <= self.exposure_drift < 1 and 0 <= self.white_balance_drift < 1
                and 0 <= self.shadow <= 1):
            raise ValueError('exposure_drift and white_balance_drift must be in [0, 1), shadow in '
                             '[0, 1]')


@dataclasses.dataclass(frozen=True)
class TableLayout:
    """Where objects are put: a rectangle of the table in robot mm, and how many objects.

    The default rectangle is inside the Magician's suction-cup reach at table height (about 204 to
    324 mm from the base at z = -40 mm).
    """

    x_range_mm: Tuple[float, float] = (215.0, 285.0)
    y_range_mm: Tuple[float, float] = (-100.0, 100.0)
    n_objects: int = 4
    attempts: int = 500


@dataclasses.dataclass(frozen=True)
class ModelView:
    """How the localizer and the finder must see a world: their parameters of the same names.

    ``object_size_mm`` is shown at the model's trained size; ``box_mm`` (robot x_min, x_max,
    y_min, y_max) is the table the view keeps to; ``turns`` the number the objects are taught at.
    """

    object_size_mm: float
    box_mm: Tuple[float, float, float, float]
    turns: int


# The realistic world's objects are 25-40 mm long: the view shows the middle of that range at
# the model's trained size (the ideal world's 16.25 mm is the nodes' default). Its box holds the
# layout (x 215-285, y -100-100 mm) and the hands pointing into it, not the far table a tilted
# camera also sees: over 450 pointings (seeds 0-2) the hands' boxes reached x 69-384,
# y -178-169 mm, further towards the base, where the camera looks from afar. Its objects lie at
# any yaw: they are taught at the shipped weights file's 12 turns.
REALISTIC_MODEL_VIEW = ModelView(float(np.mean(Realism().object_size_mm)),
                                 (50.0, 400.0, -200.0, 200.0), 12)


@dataclasses.dataclass(frozen=True)
class TableObject:
    """Ground truth of one object: name, centre in robot mm, size (longer side) in mm.

    ``yaw_deg``: its turn on the table, counter-clockwise seen from above (0 in the ideal world).
    """

    name: str
    xy_mm: Tuple[float, float]
    size_mm: float
    attached: bool = False
    yaw_deg: float = 0.0


@dataclasses.dataclass(frozen=True)
class HandState:
    """The pointing hand as drawn: image-space (pixels, the vision package's angle convention)."""

    target: str
    centre_px: Tuple[float, float]
    fingertip_px: Tuple[float, float]
    pointing_deg: float
    box_px: Tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class Grasp:
    """What happened when the cup last switched on.

    ``attached``: the object picked up, or None; ``nearest``: the closest object on the table and
    ``distance_mm`` from the cup's (x, y) to its centre, whether or not it was picked.
    """

    tool_pose: Pose
    attached: Optional[str]
    nearest: Optional[str]
    distance_mm: float


@dataclasses.dataclass
class _Object:
    sprite: Sprite
    xy: np.ndarray
    size_mm: float
    yaw_deg: float = 0.0


class SimWorld:
    """A table of emoji objects, a hand that points, a suction cup; rendered by a camera."""

    def __init__(self, objects: Sequence[Sprite], hands: Sequence[HandSprite], seed: int = 0,
                 camera: VirtualCamera = VirtualCamera(), scene: SceneConfig = SceneConfig(),
                 layout: TableLayout = TableLayout(), board: BoardSpec = BoardSpec(),
                 board_pose: BoardPose = BoardPose(), noise_sigma: float = 2.0,
                 grip_z_tolerance_mm: float = 8.0, draw_tool: bool = False,
                 tool_pose_source: Optional[Callable[[], Pose]] = None,
                 realism: Optional[Realism] = None) -> None:
        """Lay out ``layout.n_objects`` objects drawn from ``objects`` (deterministic by ``seed``).

        ``objects``/``hands`` are the sprite pools (by default the held-out 'test' splits, see
        :meth:`from_font`); ``scene`` gives the training scale; ``noise_sigma`` the camera's pixel
        noise (grey levels); an object is picked when the cup switches on within its half size of
        its centre (x, y) and within ``grip_z_tolerance_mm`` of the table. ``draw_tool`` draws the
        cup as a small ring. ``tool_pose_source``, when given, is read at every render.
        ``realism`` makes the realistic world (None: the ideal one).
        """
        if layout.n_objects < 1 or len({assets.identity_key(s.name) for s in objects}) \
                < layout.n_objects + 1:
            raise ValueError('the world needs at least %d distinct object sprites for %d objects '
                             'on the table (one more to rearrange with new distractors)'
                             % (layout.n_objects + 1, layout.n_objects))
        if not hands:
            raise ValueError('the world needs at least one pointing-hand sprite')
        self.camera = camera
        self.scene = scene
        self.layout = layout
        self.board = board
        self.board_pose = board_pose
        self.noise_sigma = noise_sigma
        self.grip_z_tolerance_mm = grip_z_tolerance_mm
        self.draw_tool = draw_tool
        self.tool_pose_source = tool_pose_source
        self.realism = realism
        self._pool = list(objects)
        self._rng = np.random.default_rng([seed, 0])
        self._noise_rng = np.random.default_rng([seed, 1])
        self._light_rng = np.random.default_rng([seed, 3])
        self._placement_rng = np.random.default_rng([seed, 4])
        self._robot_to_pixel = camera.robot_to_pixel_matrix()
        self._lens: Optional[Lens] = None
        self._pad = (0, 0)
        self._hand_scale = 1.0  # of the hand shown, against the training scenes' hands
        if realism is not None:
            self._lens = Lens(camera.calibration())
            self._pad = self._lens.pad
            self._sensor = Sensor(realism.vignetting, noise_sigma, realism.shot_noise,
                                  realism.jpeg_quality)
            self._falloff = self._sensor.falloff(camera.size)
            self._noise = NoiseBank(self._noise_rng, (camera.size[1], camera.size[0], 3))
        self.light = Light()
        self._draw_light()
        # The vision package's generator places hands exactly as in its training scenes.
        self._generator = scenes.SceneGenerator(self._pool, hands,
                                                dataclasses.replace(scene, image_size=camera.size))
        canvas = (camera.size[0] + 2 * self._pad[0], camera.size[1] + 2 * self._pad[1])
        self._table = scenes.backdrop(np.random.default_rng([seed, 2]), canvas)
        self._still_key: Optional[list] = None  # what _still_image shows lying on the table
        self._still_image = self._table
        self._still_sprites: List[Sprite] = []
        self._lock = threading.RLock()
        self._objects: List[_Object] = []
        self._hand: Optional[HandState] = None
        self._hand_rgba: Optional[np.ndarray] = None
        self._target: Optional[str] = None
        self._attached: Optional[Tuple[_Object, np.ndarray]] = None  # object, offset from cup
        self._tool: Pose = (200.0, 0.0, 50.0, 0.0)
        self._board_shown = False
        self._last_grasp: Optional[Grasp] = None
        self._board_layer: Optional[Tuple[np.ndarray, np.ndarray]] = None
        self._placements: List[BoardPlacement] = []
        self._placement: Optional[int] = None  # None: the board at its calibration pose
        self._shadow_rgba: Optional[np.ndarray] = None
        self._hand_centre: Tuple[float, float] = (0.0, 0.0)  # ideal pixels, as drawn
        self._arrange(self._draw_sprites(layout.n_objects, []))

    def _draw_light(self) -> None:
        if self.realism is not None:
            self.light = Light.draw(self._light_rng, self.realism.exposure_drift,
                                    self.realism.white_balance_drift)
            self._gain = gain_map(self.light, self._falloff)

    @classmethod
    def from_font(cls, split: str = 'test', **kwargs) -> 'SimWorld':
        """Return a world with the emoji sprites of ``split`` (default: the held-out ones).

        Keyword arguments are those of the constructor.
        """
        return cls(assets.load_object_sprites(split), assets.load_hand_sprites(split), **kwargs)

    # Layout.

    def _draw_sprites(self, count: int, keep: Sequence[Sprite]) -> List[Sprite]:
        """Return ``count`` pool sprites whose identities differ from each other and from ``keep``.

        Sprites on the table now are avoided while the pool allows, so new distractors are new.
        """
        taken = {assets.identity_key(s.name) for s in keep}
        present = {assets.identity_key(o.sprite.name) for o in self._objects}
        fresh = [s for s in self._pool if assets.identity_key(s.name) not in taken | present]
        spare = [s for s in self._pool if assets.identity_key(s.name) in present - taken]
        chosen: List[Sprite] = []
        for candidates in (fresh, spare):
            for index in self._rng.permutation(len(candidates)):
                sprite = candidates[index]
                key = assets.identity_key(sprite.name)
                if len(chosen) < count and key not in taken:
                    chosen.append(sprite)
                    taken.add(key)
        return chosen

    def _box_px(self, sprite: Sprite, xy: np.ndarray, size_mm: float,
                yaw_deg: float = 0.0) -> scenes.Box:
        if self.realism is not None:
            _, matrix, shape = self._lying_sprite(sprite, xy, size_mm, yaw_deg)
            h, w = shape
            corners = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], np.float64)
            drawn = corners @ matrix.T
            return (float(drawn[:, 0].min()), float(drawn[:, 1].min()),
                    float(drawn[:, 0].max()), float(drawn[:, 1].max()))
        size_px = self._size_px(xy, size_mm)
        shape = scenes.resize_longer(sprite.rgba, size_px).shape[:2]
        return scenes.centred_box(self._pixel(xy), shape)

    def _lying_sprite(self, sprite: Sprite, xy: np.ndarray, size_mm: float,
                      yaw_deg: float) -> Tuple[np.ndarray, np.ndarray, Tuple[int, int]]:
        """Return (rgba, 2x3 matrix, (h, w)): the sprite and its map to ideal pixels, lying.

        The map is the camera's local perspective at the object's centre applied to the sprite
        turned by ``yaw_deg`` on the table: sprite right is robot -y and sprite down robot -x
        at yaw 0, as the ideal world's camera straight down shows it. Cell pixel convention on
        both sides.
        """
        rgba = scenes.resize_longer(sprite.rgba, self._size_px(xy, size_mm))
        h, w = rgba.shape[:2]
        mm_per_px = size_mm / max(h, w)
        step = 0.5
        points = apply_homography(self._robot_to_pixel, [xy, xy + [step, 0.0], xy + [0.0, step]])
        jacobian = np.column_stack([points[1] - points[0], points[2] - points[0]]) / step
        yaw = math.radians(yaw_deg)
        turn = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        linear = jacobian @ turn @ np.array([[0.0, -1.0], [-1.0, 0.0]]) * mm_per_px
        offset = points[0] - linear @ np.array([w / 2, h / 2])
        return rgba, np.column_stack([linear, offset]), (h, w)

    def _size_px(self, xy: np.ndarray, size_mm: float) -> int:
        return max(1, int(round(size_mm * self.camera.scale_at(float(xy[0]), float(xy[1])))))

    def _pixel(self, xy: np.ndarray) -> Tuple[float, float]:
        u, v = apply_homography(self._robot_to_pixel, xy)[0]
        return float(u), float(v)

    def _arrange(self, sprites: Sequence[Sprite]) -> None:
        """Put ``sprites`` at random non-overlapping places of the layout rectangle."""
        rng = self._rng
        low_size, high_size = self.scene.object_size_px
        width, height = self.camera.size
        for _ in range(self.layout.attempts):
            placed: List[_Object] = []
            boxes: List[scenes.Box] = []
            for sprite in sprites:
                if self.realism is None:
                    size_mm = float(rng.integers(low_size, high_size + 1)) / self.camera.px_per_mm
                else:
                    size_mm = float(rng.uniform(*self.realism.object_size_mm))
                for _ in range(self.layout.attempts):
                    xy = np.array([rng.uniform(*self.layout.x_range_mm),
                                   rng.uniform(*self.layout.y_range_mm)])
                    yaw = 0.0 if self.realism is None else float(rng.uniform(0.0, 360.0))
                    box = self._box_px(sprite, xy, size_mm, yaw)
                    inside = box[0] >= 0 and box[1] >= 0 and box[2] <= width and box[3] <= height
                    if inside and scenes.boxes_clear(box, boxes, self.scene.gap_px):
                        placed.append(_Object(sprite, xy, size_mm, yaw))
                        boxes.append(box)
                        break
            if len(placed) == len(sprites):
                self._objects = placed
                return
        raise RuntimeError('cannot fit %d objects into x %s, y %s mm without overlap: enlarge '
                           'the layout rectangle or put fewer objects'
                           % (len(sprites), self.layout.x_range_mm, self.layout.y_range_mm))

    def _on_table(self) -> List[_Object]:
        held = self._attached[0] if self._attached else None
        return [o for o in self._objects if o is not held]

    def _find(self, name: str) -> _Object:
        for obj in self._objects:
            if obj.sprite.name == name:
                return obj
        raise KeyError('no object %r in the world (objects: %s)'
                       % (name, ', '.join(o.sprite.name for o in self._objects)))

    # The scripted person.

    def point_at(self, choice: Choice = None) -> str:
        """Show a hand pointing at an object on the table and return that object's name.

        ``choice``: None (a random object, from the world's seeded stream), a
        ``numpy.random.Generator`` (a random object from it), an index into :meth:`names`, or a
        name. The hand is placed and turned as in the training scenes: its fingertip 24-64 px
        (``SceneConfig.hand_distance_px``) from the target, no other object in the cone around the
        pointing ray, clear of every object, inside the image. Raises KeyError/IndexError for an
        unknown object, RuntimeError when no such hand placement exists (call :meth:`shuffle`).
        """
        with self._lock:
            rng = choice if isinstance(choice, np.random.Generator) else self._rng
            table = self._on_table()
            if isinstance(choice, str):
                candidates = [self._find(choice)]
            elif isinstance(choice, (int, np.integer)) and not isinstance(choice, bool):
                candidates = [table[choice]]
            else:
                candidates = [table[i] for i in rng.permutation(len(table))]
            for target in candidates:
                if self._place_hand(target, rng):
                    return target.sprite.name
            raise RuntimeError('no hand placement points at %s without another object in its '
                               'beam: call shuffle() for a new arrangement'
                               % ' or '.join(c.sprite.name for c in candidates))

    def point_again(self) -> str:
        """Show the hand pointing anew at the object last pointed at, as a person told to.

        The placement is drawn afresh as in :meth:`point_at`; the table stays as it is. Raises
        LookupError before any pointing, RuntimeError as :meth:`point_at`.
        """
        with self._lock:
            if self._target is None:
                raise LookupError('no object has been pointed at yet: call point_at() first')
            return self.point_at(self._target)

    def _place_hand(self, target: _Object, rng: np.random.Generator) -> bool:
        target_box = self._box_px(target.sprite, target.xy, target.size_mm, target.yaw_deg)
        others = [o for o in self._on_table() if o is not target]
        boxes = [self._box_px(o.sprite, o.xy, o.size_mm, o.yaw_deg) for o in others]
        scale = self._hand_scale_at(target.xy)
        for _ in range(self.layout.attempts):
            placed = self._generator.place_hand(rng, target_box, scale)
            if placed is None:
                continue
            rgba, centre, box, tip, angle = placed
            outside_beam = self._generator.off_cone(tip, angle)
            if scenes.boxes_clear(box, boxes, self.scene.gap_px) and all(
                    outside_beam(self._pixel(o.xy)) for o in others):
                self._hand_rgba = rgba
                self._hand_centre = centre
                self._hand_scale = scale
                self._shadow_rgba = self._shadow(rgba) if self.realism is not None else None
                self._hand = self._hand_state(HandState(
                    target.sprite.name, centre, (float(tip[0]), float(tip[1])), angle,
                    tuple(float(value) for value in box)))
                self._target = target.sprite.name
                return True
        return False

    def _hand_scale_at(self, xy: np.ndarray) -> float:
        """Return the hand's scale for a target at ``xy``: 1 in the ideal world.

        In the realistic world a hand is as large beside an object as in the training scenes,
        wherever on the table: it shrinks with the camera's scale there, as the objects do.
        """
        if self.realism is None:
            return 1.0
        return (float(np.mean(self.realism.object_size_mm))
                * self.camera.scale_at(float(xy[0]), float(xy[1]))
                / float(np.mean(self.scene.object_size_px)))

    def _hand_state(self, ideal: HandState) -> HandState:
        """Return the hand as the frame shows it: through the lens in the realistic world."""
        if self._lens is None:
            return ideal
        x0, y0, x1, y1 = ideal.box_px
        t = np.linspace(0.0, 1.0, 9)
        outline = np.concatenate([np.stack([x0 + (x1 - x0) * t, np.full(9, y0)], 1),
                                  np.stack([x0 + (x1 - x0) * t, np.full(9, y1)], 1),
                                  np.stack([np.full(9, x0), y0 + (y1 - y0) * t], 1),
                                  np.stack([np.full(9, x1), y0 + (y1 - y0) * t], 1)])
        seen = self._lens.to_image(outline)
        centre, tip = self._lens.to_image([ideal.centre_px, ideal.fingertip_px])
        box = tuple(float(v) for v in (*seen.min(axis=0), *seen.max(axis=0)))
        return HandState(ideal.target, (float(centre[0]), float(centre[1])),
                         (float(tip[0]), float(tip[1])), ideal.pointing_deg, box)

    def _shadow(self, hand_rgba: np.ndarray) -> np.ndarray:
        """Return the hand's soft shadow as an RGBA sprite of black with blurred alpha."""
        sigma = 3.0 * self._hand_scale
        border = int(math.ceil(3 * sigma))
        alpha = np.pad(hand_rgba[:, :, 3].astype(np.float32), border)
        alpha = cv2.GaussianBlur(alpha, (0, 0), sigma) * self.realism.shadow
        shadow = np.zeros(alpha.shape + (4,), np.uint8)
        shadow[:, :, 3] = np.clip(alpha + 0.5, 0, 255).astype(np.uint8)
        return shadow

    def shuffle(self) -> None:
        """Take the hand away, put new distractors and rearrange everything on the table.

        The last object pointed at (the taught one) stays, at a new place; an object held by the
        cup stays on the cup.
        """
        with self._lock:
            self._hand, self._hand_rgba = None, None
            self._draw_light()
            held = self._attached[0] if self._attached else None
            keep = [o.sprite for o in self._objects
                    if o.sprite.name == self._target and o is not held]
            count = self.layout.n_objects - len(keep) - (1 if held else 0)
            sprites = keep + self._draw_sprites(count, keep + ([held.sprite] if held else []))
            self._arrange(sprites)
            if held:
                self._objects.append(held)

    def show_board(self, shown: bool) -> None:
        """Lay the board on the table at its calibration pose (it covers the objects), or not."""
        with self._lock:
            self._board_shown = bool(shown)
            if self._placement is not None:
                self._placement, self._board_layer = None, None

    def move_board(self) -> Tuple[int, BoardPlacement]:
        """Hold the board at the next of a seeded set of placements; return (index, placement).

        The placements (:func:`~pointing_teach.sim.camera.board_placements`) spread over the
        frame, half of them tilted out of the table plane; after the last the first comes again.
        Raises ValueError when the board cannot be held fully in view that many ways.
        """
        with self._lock:
            if not self._placements:
                self._placements = board_placements(self.camera, self.board, BOARD_PLACEMENTS,
                                                    self._placement_rng)
            index = 0 if self._placement is None else (self._placement + 1) % len(
                self._placements)
            self._placement, self._board_layer = index, None
            self._board_shown = True
            return index, self._placements[index]

    @property
    def board_shown(self) -> bool:
        """Whether the calibration board lies on the table."""
        return self._board_shown

    @property
    def board_placements(self) -> List[BoardPlacement]:
        """The placements :meth:`move_board` cycles through (empty before its first call)."""
        return list(self._placements)

    # The arm.

    def set_tool_pose(self, pose: Pose) -> None:
        """Move the cup to ``pose`` (x, y, z mm, r deg); a held object moves with it."""
        with self._lock:
            self._tool = tuple(float(value) for value in pose)
            if self._attached:
                held, offset = self._attached
                held.xy = np.array(self._tool[:2]) + offset

    def on_suction_change(self, on: bool, pose: Pose) -> Optional[str]:
        """Hear the cup switch on or off at ``pose``; return the object picked up or dropped.

        On: the nearest object whose centre lies within half its size of the cup's (x, y) is
        attached, if the cup is within ``grip_z_tolerance_mm`` of the table. Off: a held object
        is left where it is (the cup's position plus the offset it was picked with).
        """
        with self._lock:
            self.set_tool_pose(pose)
            if not on:
                if not self._attached:
                    return None
                held = self._attached[0]
                self._attached = None
                return held.sprite.name
            if self._attached:
                return None
            cup = np.array(self._tool[:2])
            table = self._on_table()
            distances = [float(np.linalg.norm(o.xy - cup)) for o in table]
            nearest = table[int(np.argmin(distances))] if table else None
            distance = min(distances, default=math.inf)
            touching = abs(self._tool[2] - self.camera.table_z_mm) <= self.grip_z_tolerance_mm
            picked = None
            if nearest is not None and touching and distance <= nearest.size_mm / 2:
                self._attached = (nearest, nearest.xy - cup)
                picked = nearest.sprite.name
            self._last_grasp = Grasp(self._tool, picked,
                                     nearest.sprite.name if nearest else None, distance)
            return picked

    # Ground truth.

    def names(self) -> List[str]:
        """Return the names of the objects on the table (not the one on the cup)."""
        with self._lock:
            return [o.sprite.name for o in self._on_table()]

    def objects(self) -> List[TableObject]:
        """Return every object's ground truth, the held one included."""
        with self._lock:
            held = self._attached[0] if self._attached else None
            return [TableObject(o.sprite.name, (float(o.xy[0]), float(o.xy[1])), o.size_mm,
                                o is held, o.yaw_deg) for o in self._objects]

    def position_mm(self, name: str) -> Tuple[float, float]:
        """Return an object's centre (x, y) in robot mm."""
        with self._lock:
            xy = self._find(name).xy
            return float(xy[0]), float(xy[1])

    def true_pixel(self, name: str) -> Tuple[float, float]:
        """Return the frame pixel (u, v) where an object's centre appears (through the lens)."""
        with self._lock:
            pixel = self._pixel(self._find(name).xy)
        if self._lens is None:
            return pixel
        u, v = self._lens.to_image([pixel])[0]
        return float(u), float(v)

    @property
    def target(self) -> Optional[str]:
        """The object last pointed at (the one to teach), or None before any pointing."""
        return self._target

    @property
    def hand(self) -> Optional[HandState]:
        """The hand as drawn, or None when no hand is shown."""
        return self._hand

    @property
    def attached(self) -> Optional[str]:
        """The name of the object on the cup, or None."""
        with self._lock:
            return self._attached[0].sprite.name if self._attached else None

    @property
    def last_grasp(self) -> Optional[Grasp]:
        """What the cup touched when it last switched on, or None before that."""
        return self._last_grasp

    @property
    def tool_pose(self) -> Pose:
        """The cup's last known pose (x, y, z mm, r deg)."""
        return self._tool

    # The camera.

    def render(self) -> np.ndarray:
        """Return the camera image, (H, W, 3) uint8 RGB: the world as it is now, with noise."""
        if self.tool_pose_source is not None:
            self.set_tool_pose(self.tool_pose_source())
        with self._lock:
            image = self._still_table()
            if self._board_shown:
                self._draw_board(image)
            if self._hand is not None:
                centre = self._canvas(self._hand_centre)
                if self._shadow_rgba is not None:
                    offset = np.array(self.realism.shadow_offset_px) * self._hand_scale
                    scenes.paste_sprite(image, self._shadow_rgba, tuple(centre + offset))
                scenes.paste_sprite(image, self._hand_rgba, tuple(centre))
            if self._attached:
                self._paste(image, self._attached[0])
            if self.draw_tool:
                centre = tuple(int(round(c)) for c in self._canvas(
                    self._pixel(np.array(self._tool[:2]))))
                cv2.circle(image, centre, _TOOL_MARKER_RADIUS_PX, (128, 128, 128), 1, cv2.LINE_AA)
            if self._lens is not None:
                return expose(self._lens.form(image), self._gain, self._sensor,
                              self._noise.draw(self._noise_rng))
            noise = self._noise_rng.normal(0.0, self.noise_sigma, image.shape)
        return np.clip(image + noise, 0, 255).astype(np.uint8)

    def _still_table(self) -> np.ndarray:
        """Return a copy of the table with the objects lying on it.

        They lie still between shuffles, and pasting them is a third of a frame's work: they
        are pasted again only when one of them was moved, turned, taken or put back.
        """
        lying = self._on_table()
        # The sprites are kept beside the key, so that no id in it is reused meanwhile.
        key = [(id(obj.sprite), tuple(obj.xy), obj.size_mm, obj.yaw_deg) for obj in lying]
        if key != self._still_key:
            self._still_image = self._table.copy()
            for obj in lying:
                self._paste(self._still_image, obj)
            self._still_key, self._still_sprites = key, [obj.sprite for obj in lying]
        return self._still_image.copy()

    def _canvas(self, pixel: Sequence[float]) -> np.ndarray:
        """Return where an ideal pinhole pixel lies on the (padded) canvas."""
        return np.asarray(pixel, np.float64) + self._pad

    def _paste(self, image: np.ndarray, obj: _Object) -> None:
        if self.realism is None:
            scenes.paste_sprite(image, obj.sprite.rgba, self._pixel(obj.xy),
                                self._size_px(obj.xy, obj.size_mm))
            return
        rgba, matrix, _ = self._lying_sprite(obj.sprite, obj.xy, obj.size_mm, obj.yaw_deg)
        box = self._box_px(obj.sprite, obj.xy, obj.size_mm, obj.yaw_deg)
        x0, y0 = (int(math.floor(v)) - 1 + pad for v, pad in zip(box[:2], self._pad))
        x1, y1 = (int(math.ceil(v)) + 1 + pad for v, pad in zip(box[2:], self._pad))
        height, width = image.shape[:2]
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
        if x1 <= x0 or y1 <= y0:
            return
        # To the patch's OpenCV indices (pixel centres at integers) from the sprite's.
        to_patch = np.array([[1, 0, self._pad[0] - x0 - 0.5], [0, 1, self._pad[1] - y0 - 0.5],
                             [0, 0, 1]]) @ np.vstack([matrix, [0, 0, 1]]) @ np.array(
            [[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])
        premultiplied = rgba.astype(np.float32)
        premultiplied[:, :, :3] *= premultiplied[:, :, 3:] / 255.0
        drawn = cv2.warpAffine(premultiplied, to_patch[:2], (x1 - x0, y1 - y0),
                               flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        alpha = drawn[:, :, 3:] / 255.0
        region = image[y0:y1, x0:x1].astype(np.float32)
        image[y0:y1, x0:x1] = np.clip(drawn[:, :, :3] + region * (1 - alpha) + 0.5, 0,
                                      255).astype(np.uint8)

    def _draw_board(self, image: np.ndarray) -> None:
        """Paint the board's sheet over the image."""
        if self._board_layer is None:
            if self._placement is None and self._lens is None:
                grey, cover = board_view(self.camera, self.board, self.board_pose)
            else:
                grey, cover = self._sheet_on_canvas()
            self._board_layer = grey[:, :, None], cover[:, :, None]
        grey, cover = self._board_layer
        image[:] = (image * (1 - cover) + grey * cover + 0.5).astype(np.uint8)

    def _sheet_on_canvas(self) -> Tuple[np.ndarray, np.ndarray]:
        """Return the sheet at its calibration pose or current placement, on the canvas."""
        if self._placement is None:
            pose = self.board_pose
            yaw = math.radians(pose.yaw_deg)
            rotation = np.array([[math.cos(yaw), -math.sin(yaw), 0],
                                 [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
            origin = np.array([*pose.origin_mm, self.camera.table_z_mm])
        else:
            placement = self._placements[self._placement]
            rotation, origin = np.array(placement.rotation), np.array(placement.origin_mm)
        shift = np.array([[1, 0, self._pad[0]], [0, 1, self._pad[1]], [0, 0, 1]])
        matrix = shift @ self.camera.plane_to_pixel_matrix(rotation, origin)
        # The largest scale the sheet has anywhere on the canvas sets the texture's resolution;
        # half as fine again as that keeps the corners' aliasing well under the detector's error.
        span = self.board.square_mm * np.array([self.board.cols + 3, self.board.rows + 3])
        corners = np.array([[0, 0], [span[0], 0], [0, span[1]], span]) - 2 * self.board.square_mm
        scale = max(np.linalg.norm(apply_homography(matrix, [c + [1.0, 0.0]])
                                   - apply_homography(matrix, [c])) for c in corners)
        return sheet_view(self.board, matrix, image_size(self._table), 1.5 * scale)

    def truth(self) -> Dict[str, object]:
        """Return the ground truth as a JSON-ready dict, for demo reports and logs."""
        with self._lock:
            return {
                'target': self._target,
                'attached': self.attached,
                'tool_pose': list(self._tool),
                'objects': [dataclasses.asdict(o) for o in self.objects()],
                'board_shown': self._board_shown,
                'board_placement': (None if self._placement is None else dict(
                    index=self._placement,
                    **dataclasses.asdict(self._placements[self._placement]))),
                'world': 'ideal' if self.realism is None else 'realistic',
                'light': dataclasses.asdict(self.light),
                'last_grasp': (dataclasses.asdict(self._last_grasp)
                               if self._last_grasp else None),
            }


def image_size(image: np.ndarray) -> Tuple[int, int]:
    """Return an image's (width, height)."""
    return image.shape[1], image.shape[0]
