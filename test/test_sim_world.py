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

"""The simulated world: camera mapping, pointing, shuffling, the suction cup, determinism."""

import math

import numpy as np
import pytest

from pointing_teach.robot.kinematics import Workspace
from pointing_teach.sim.camera import VirtualCamera
from pointing_teach.sim.world import SimWorld, TableLayout
from pointing_teach.vision import assets, scenes

TABLE_Z = -40.0


@pytest.fixture(scope='module')
def sprites():
    return assets.load_object_sprites('test'), assets.load_hand_sprites('test')


@pytest.fixture
def world(sprites):
    return SimWorld(*sprites, seed=5)


def test_camera_mapping_is_a_consistent_homography_with_perspective():
    camera = VirtualCamera()
    for x, y in [(215.0, -100.0), (285.0, 100.0), (250.0, 0.0), (120.0, 180.0)]:
        u, v = camera.robot_to_pixel(x, y)
        assert np.allclose(camera.pixel_to_robot(u, v), (x, y), atol=1e-9)
    assert np.allclose(camera.robot_to_pixel(250.0, 0.0), (320.0, 240.0))
    # Image up is robot +x, image right is robot -y.
    assert camera.robot_to_pixel(300.0, 0.0)[1] < 240.0
    assert camera.robot_to_pixel(250.0, -50.0)[0] > 320.0
    # Not a plain scaling: the scale changes across the image by a few percent.
    near, far = camera.scale_at(150.0, 0.0), camera.scale_at(350.0, 0.0)
    assert 0.02 < abs(far - near) / camera.px_per_mm < 0.2
    assert abs(camera.scale_at(250.0, 0.0) - camera.px_per_mm) < 0.01


def test_objects_sit_in_the_reachable_layout_at_the_training_scale(world):
    low, high = world.scene.object_size_px
    workspace = Workspace()
    for _ in range(5):
        for obj in world.objects():
            x, y = obj.xy_mm
            assert 215.0 <= x <= 285.0 and -100.0 <= y <= 100.0
            workspace.check_pose((x, y, TABLE_Z, 0.0))  # raises when the arm cannot reach it
            size_px = obj.size_mm * world.camera.scale_at(x, y)
            assert low - 1.5 <= size_px <= high + 1.5
            assert np.allclose(world.true_pixel(obj.name), world.camera.robot_to_pixel(x, y))
        world.shuffle()


def test_point_at_names_an_object_on_the_table_as_in_training(world):
    config = world.scene
    for choice in [None, np.random.default_rng(3), 2, world.names()[1]]:
        name = world.point_at(choice)
        assert name in world.names() and world.target == name
        hand = world.hand
        assert hand.target == name
        target = np.array(world.true_pixel(name))
        tip = np.array(hand.fingertip_px)
        distance = np.linalg.norm(target - tip)
        assert config.hand_distance_px[0] - 2 <= distance <= config.hand_distance_px[1] + 2
        ray = (target - tip) / distance
        # The hand aims at the centre of the target's drawn box (whole pixels): within a degree.
        assert math.degrees(math.atan2(ray[1], ray[0])) == pytest.approx(
            (hand.pointing_deg + 180) % 360 - 180, abs=1.0)
        for other in world.names():
            if other != name:
                offset = np.array(world.true_pixel(other)) - tip
                angle = math.degrees(math.acos(offset @ ray / np.linalg.norm(offset)))
                assert angle > config.cone_half_angle_deg
    assert world.point_at(2) == world.names()[2]
    with pytest.raises(KeyError, match='no object'):
        world.point_at('no such emoji')


def test_point_again_places_the_hand_anew_at_the_same_object(sprites):
    world = SimWorld(*sprites, seed=4, noise_sigma=0.0)
    with pytest.raises(LookupError, match='point_at'):
        world.point_again()
    name = world.point_at()
    table = [(o.name, o.xy_mm, o.yaw_deg) for o in world.objects()]
    tips = {world.hand.fingertip_px}
    for _ in range(3):
        assert world.point_again() == name == world.target == world.hand.target
        tips.add(world.hand.fingertip_px)
    assert len(tips) == 4, 'the hand must be placed anew each time'
    assert [(o.name, o.xy_mm, o.yaw_deg) for o in world.objects()] == table


def test_hand_is_drawn_and_goes_away_on_shuffle(sprites):
    world = SimWorld(*sprites, seed=2, noise_sigma=0.0)
    before = world.render()
    world.point_at()
    box = [int(round(v)) for v in world.hand.box_px]
    with_hand = world.render()
    assert np.abs(with_hand[box[1]:box[3], box[0]:box[2]].astype(int)
                  - before[box[1]:box[3], box[0]:box[2]]).max() > 50
    world.shuffle()
    assert world.hand is None


def test_shuffle_keeps_the_target_and_brings_new_distractors(world):
    target = world.point_at()
    for _ in range(3):
        old = {o.name: o.xy_mm for o in world.objects()}
        world.shuffle()
        names = world.names()
        assert target in names and len(names) == world.layout.n_objects
        assert world.position_mm(target) != old[target]
        distractors = set(names) - {target}
        assert distractors and distractors.isdisjoint(old)
        assert world.target == target


def test_suction_picks_carries_and_drops_the_object_under_the_cup(sprites):
    world = SimWorld(*sprites, seed=7, noise_sigma=0.0)
    target = world.point_at()
    world.shuffle()
    x, y = world.position_mm(target)
    old_pixel = world.true_pixel(target)
    # The cup comes down 3 mm off the centre and switches on.
    assert world.on_suction_change(True, (x + 3.0, y, TABLE_Z + 2.0, 0.0)) == target
    assert world.attached == target and target not in world.names()
    assert world.last_grasp.attached == target
    assert world.last_grasp.distance_mm == pytest.approx(3.0)
    # It follows the tool, keeping its offset from the cup.
    world.set_tool_pose((x + 3.0, y, 30.0, 0.0))
    world.set_tool_pose((230.0, -120.0, 30.0, 0.0))
    assert np.allclose(world.position_mm(target), (227.0, -120.0))
    image = world.render()
    assert world.on_suction_change(False, (230.0, -120.0, TABLE_Z, 0.0)) == target
    assert world.attached is None and target in world.names()
    assert np.allclose(world.position_mm(target), (227.0, -120.0))
    # The camera shows it at its new place and no longer at the old one.
    assert np.allclose(world.render(), image)
    empty = SimWorld(*sprites, seed=7, noise_sigma=0.0, layout=TableLayout(n_objects=1))
    table = empty.render().astype(int)  # same seed, same table backdrop
    lone = np.array(empty.true_pixel(empty.names()[0]))
    assert min(np.linalg.norm(lone - world.true_pixel(target)),
               np.linalg.norm(lone - old_pixel)) > 40

    def change_at(pixel):
        u, v = (int(c) for c in pixel)
        return np.abs(image[v - 6:v + 7, u - 6:u + 7] - table[v - 6:v + 7, u - 6:u + 7]).mean()

    assert change_at(world.true_pixel(target)) > 20
    assert change_at(old_pixel) < 1


def test_each_frame_is_the_one_a_world_rendering_only_then_draws(sprites):
    # The table with its lying objects is kept between frames, so each change must redraw it.
    def pick(world):
        x, y = world.position_mm(world.target)
        assert world.on_suction_change(True, (x, y, TABLE_Z + 2.0, 0.0)) == world.target

    steps = [lambda world: world.point_at(), lambda world: world.shuffle(), pick,
             lambda world: world.set_tool_pose((230.0, -120.0, 30.0, 0.0)),
             lambda world: world.on_suction_change(False, (230.0, -120.0, TABLE_Z, 0.0)),
             lambda world: world.shuffle()]
    watched = SimWorld(*sprites, seed=9, noise_sigma=0.0)
    for done, step in enumerate(steps, 1):
        step(watched)
        fresh = SimWorld(*sprites, seed=9, noise_sigma=0.0)
        for earlier in steps[:done]:
            earlier(fresh)
        assert np.array_equal(watched.render(), fresh.render()), done


def test_suction_away_from_objects_or_above_the_table_picks_nothing(world):
    name = world.names()[0]
    x, y = world.position_mm(name)
    assert world.on_suction_change(True, (x, y, TABLE_Z + 30.0, 0.0)) is None
    assert world.last_grasp.nearest == name and world.attached is None
    assert world.on_suction_change(False, (x, y, TABLE_Z + 30.0, 0.0)) is None
    assert world.on_suction_change(True, (100.0, 150.0, TABLE_Z, 0.0)) is None
    assert world.last_grasp.distance_mm > 50.0


def test_tool_pose_source_is_followed_at_render(sprites):
    pose = [250.0, 0.0, 0.0, 0.0]
    world = SimWorld(*sprites, seed=1, tool_pose_source=lambda: tuple(pose), draw_tool=True)
    name = world.names()[0]
    x, y = world.position_mm(name)
    world.on_suction_change(True, (x, y, TABLE_Z, 0.0))
    pose[:2] = [x + 10.0, y - 5.0]
    world.render()
    assert np.allclose(world.position_mm(name), (x + 10.0, y - 5.0))
    assert world.tool_pose == (x + 10.0, y - 5.0, 0.0, 0.0)


def test_rendering_is_deterministic_by_seed(sprites):
    def run(seed):
        world = SimWorld(*sprites, seed=seed)
        frames = [world.render()]
        world.point_at()
        frames.append(world.render())
        world.shuffle()
        world.show_board(True)
        frames.append(world.render())
        return frames, world.truth()

    first, truth = run(11)
    again, truth_again = run(11)
    other, _ = run(12)
    assert all(np.array_equal(a, b) for a, b in zip(first, again)) and truth == truth_again
    assert not np.array_equal(first[0], other[0])
    assert first[0].shape == (480, 640, 3) and first[0].dtype == np.uint8
    # Frames carry fresh camera noise, like a real camera.
    world = SimWorld(*sprites, seed=11)
    assert not np.array_equal(world.render(), world.render())


def test_the_board_covers_the_table_when_shown(world):
    world.show_board(True)
    assert world.board_shown
    image = world.render().astype(int)
    u, v = world.camera.robot_to_pixel(*world.board_pose.origin_mm)
    # Around the origin corner: the black square diagonally outwards, white beside it.
    step = world.board.square_mm / 2
    yaw = math.radians(world.board_pose.yaw_deg)
    ex, ey = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    origin = np.array(world.board_pose.origin_mm)
    black = world.camera.robot_to_pixel(*(origin - step * ex - step * ey))
    white = world.camera.robot_to_pixel(*(origin + step * ex - step * ey))
    assert image[int(black[1]), int(black[0])].mean() < 60
    assert image[int(white[1]), int(white[0])].mean() > 200
    world.show_board(False)
    assert not world.board_shown


def test_too_few_sprites_is_a_clear_error(sprites):
    objects, hands = sprites
    with pytest.raises(ValueError, match='at least 5 distinct object sprites'):
        SimWorld(objects[:2], hands)
    with pytest.raises(ValueError, match='hand'):
        SimWorld(objects, [])


def test_world_uses_the_vision_packages_placement():
    # The world relies on these being the training scale; a change there shows up here.
    config = scenes.SceneConfig()
    assert config.object_size_px[1] <= 34 and config.hand_distance_px[0] > 0


def test_the_emulated_arm_picks_and_places_through_the_world(sprites):
    # The cell's wiring, with the real emulator on a pty and the real driver: no mocks.
    from pointing_teach.robot.emulator import MagicianEmulator
    from pointing_teach.robot.magician import Magician

    world = SimWorld(*sprites, seed=4)
    emulator = MagicianEmulator(time_scale=0.01)
    emulator.suction_listeners.append(world.on_suction_change)
    world.tool_pose_source = lambda: emulator.pose
    arm = Magician(emulator.start())
    try:
        arm.connect()
        target = world.point_at()
        world.shuffle()
        x, y = world.position_mm(target)
        arm.pick_and_place((x, y), TABLE_Z, (200.0, 120.0, TABLE_Z + 10.0, 0.0))
    finally:
        arm.close()
        emulator.stop()
    assert world.last_grasp.attached == target and world.last_grasp.distance_mm < 0.1
    assert world.attached is None
    assert np.allclose(world.position_mm(target), (200.0, 120.0), atol=0.1)
    world.render()  # follows the arm, now back at its start pose, with nothing on the cup
    assert np.allclose(world.tool_pose[:3], emulator.pose[:3])


@pytest.mark.parametrize('camera', [VirtualCamera(), VirtualCamera(
    size=(800, 600), centre_mm=(230.0, 40.0), px_per_mm=2.0, distance_mm=450.0, tilt_deg=30.0)])
def test_the_calibration_projects_as_the_camera_draws(camera):
    calibration = camera.calibration()
    intrinsics = np.reshape(calibration.k, (3, 3))
    rotation, translation = camera.robot_to_camera()
    for x, y in [(150.0, -120.0), (230.0, 40.0), (330.0, 160.0)]:
        point = intrinsics @ (rotation @ [x, y, camera.table_z_mm] + translation)
        # camera_info's pixel centres are at integers, the cell's at +0.5.
        np.testing.assert_allclose(point[:2] / point[2] + 0.5, camera.robot_to_pixel(x, y),
                                   atol=1e-9)
    assert (calibration.width, calibration.height) == camera.size
