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

"""The localizer and finder nodes over rclpy: teach, store, find, and every refusal.

These tests check the nodes' behaviour, not the model's accuracy (``evaluate`` measures that),
so they run a small untrained network saved to a temporary weights file.
"""

import base64
import json
import os

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.time import Time
from sensor_msgs.msg import Image
from std_msgs.msg import String
from std_srvs.srv import Trigger

from pointing_teach.benchmarks.track import CAMERAS, camera_calibration, MovingScene
from pointing_teach.library import ObjectLibrary
from pointing_teach.nodes.finder_node import FinderNode
from pointing_teach.nodes.image_codec import array_to_image, image_to_array
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.relight import frame_light
from pointing_teach.vision.hand import write_threshold
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.views import FinderRule
from pointing_teach.vision.weights_io import rule_record, save_weights


IMAGE_AGE_S = 60.0


@pytest.fixture
def scene() -> np.ndarray:
    """Return a 200x160 RGB test image."""
    return np.random.default_rng(5).integers(0, 256, (160, 200, 3), dtype=np.uint8)


class Cell:
    """The two nodes, a camera stand-in and a client, on one executor."""

    def __init__(self, context, executor, spin_until, call, model, library_dir,
                 **finder_parameters):
        self.spin_until = spin_until
        self._call = call
        # No calibration (unless a test writes one there): the raw-frame path. The camera
        # stand-in publishes a frame once, so a machine that stalls for the 2 s default
        # between show and a call must not make it stale (test_stale_image_is_refused sets 0).
        shared = [Parameter('library_dir', value=str(library_dir)),
                  Parameter('calibration_file',
                            value=str(library_dir.parent / 'calibration.yaml')),
                  Parameter('max_image_age_s', value=IMAGE_AGE_S)]
        self.localizer = LocalizerNode(model=model, context=context,
                                       parameter_overrides=shared)
        self.finder = FinderNode(model=model, context=context, parameter_overrides=shared + [
            Parameter(k, value=v) for k, v in finder_parameters.items()])
        self.client = rclpy.create_node('client', context=context)
        self.camera = self.client.create_publisher(Image, 'image_raw', 1)
        self.received = {}
        for topic, kind in (('taught_object', PointStamped), ('object_pixel', PointStamped),
                            ('localizer/attention', Image), ('finder/attention', Image)):
            self.received[topic] = []
            self.client.create_subscription(kind, topic, self.received[topic].append, 10)
        for node in (self.localizer, self.finder, self.client):
            executor.add_node(node)

    def show(self, rgb: np.ndarray, frame_id: str = 'camera_optical', stamp=None) -> None:
        """Publish a frame (stamped now by default) and wait until both nodes hold it."""
        msg = array_to_image(rgb, 'rgb8')
        msg.header.frame_id = frame_id
        msg.header.stamp = stamp or self.client.get_clock().now().to_msg()
        before = [node.latest.received_at for node in (self.localizer, self.finder)]

        def arrived():
            return all(node.latest.received_at != seen
                       for node, seen in zip((self.localizer, self.finder), before))

        for _ in range(50):
            self.camera.publish(msg)
            if self.spin_until(arrived, timeout=0.2):
                return
        raise AssertionError('the nodes never received the frame')

    def call(self, service: str) -> Trigger.Response:
        """Call a Trigger service and return its response."""
        return self._call(self.client, service)


@pytest.fixture
def cell(ros_context, executor, spin_until, call, tiny_model, tmp_path):
    """Return a Cell on a fresh library."""
    return Cell(ros_context, executor, spin_until, call, tiny_model, tmp_path / 'objects')


def test_services_before_any_image_say_so(cell):
    teach = cell.call('teach_object')
    assert not teach.success and 'no image received on /image_raw' in teach.message
    find = cell.call('find_object')
    assert not find.success and 'no object has been taught yet' in find.message


def test_teach_stores_the_object_and_publishes_pixel_and_overlay(cell, scene, tiny_model,
                                                                 tmp_path):
    cell.show(scene, frame_id='top_camera')
    response = cell.call('teach_object')
    assert response.success, response.message
    assert response.message.startswith('object-1: taught at pixel (')
    stored = ObjectLibrary(tmp_path / 'objects').load('object-1', tiny_model.weights_sha256)
    assert stored.feature.shape == (tiny_model.feature_dim,)
    assert cell.spin_until(lambda: cell.received['taught_object']
                           and cell.received['localizer/attention'], timeout=5.0)
    pixel = cell.received['taught_object'][0]
    assert pixel.header.frame_id == 'top_camera'
    assert (pixel.point.x, pixel.point.y) == pytest.approx(stored.pixel)
    overlay = image_to_array(cell.received['localizer/attention'][0])
    assert overlay.shape == scene.shape
    assert cell.call('teach_object').message.startswith('object-2:')


def test_teach_under_a_label_and_refuse_a_bad_label(cell, scene):
    cell.show(scene)
    cell.localizer.set_parameters([Parameter('label', value='cup')])
    assert cell.call('teach_object').message.startswith('cup: taught')
    cell.localizer.set_parameters([Parameter('label', value='../etc/passwd')])
    response = cell.call('teach_object')
    assert not response.success and 'passwd' in response.message


def test_find_publishes_with_the_search_image_header(cell, scene):
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])
    search = np.ascontiguousarray(scene[:, ::-1])
    cell.show(search, frame_id='search_frame')
    response = cell.call('find_object')
    assert response.success and response.message.startswith('object-1: found at pixel (')
    assert cell.spin_until(lambda: cell.received['object_pixel'], timeout=5.0)
    assert cell.received['object_pixel'][0].header.frame_id == 'search_frame'
    assert cell.spin_until(lambda: cell.received['finder/attention'], timeout=5.0)


def test_find_sees_a_frame_in_the_light_its_object_was_taught_in(cell, scene, tiny_model,
                                                                 tmp_path):
    cell.show(scene)
    assert cell.call('teach_object').success
    stored = ObjectLibrary(tmp_path / 'objects').load('object-1', tiny_model.weights_sha256)
    assert stored.light == pytest.approx(frame_light(scene))
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])

    def overlay(match_light: bool) -> np.ndarray:
        """The find overlay, drawn over the frame as the model saw it."""
        cell.finder.set_parameters([Parameter('match_light', value=match_light)])
        cell.received['finder/attention'].clear()
        assert cell.call('find_object').success
        assert cell.spin_until(lambda: cell.received['finder/attention'], timeout=5.0)
        return image_to_array(cell.received['finder/attention'][0]).astype(float)

    as_taught = overlay(True)
    cell.show((scene * 0.6).astype(np.uint8))  # the camera's exposure dropped by 40 %
    # The median pixel: the tiny network's answer, and so the overlay's marks, may move with a
    # near tie between two spots (it did once in a full run), while the light is everywhere.
    assert np.median(np.abs(overlay(True) - as_taught)) < 3
    assert np.median(np.abs(overlay(False) - as_taught)) > 15


def test_find_below_the_threshold_is_not_found(cell, scene):
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('confidence_threshold', value=1.0)])
    response = cell.call('find_object')
    assert not response.success
    assert 'not in the latest image' in response.message and 'threshold 1.00' in response.message
    cell.spin_until(lambda: cell.received['finder/attention'], timeout=2.0)
    assert cell.received['object_pixel'] == []


def test_unknown_object_is_refused_by_name(cell, scene):
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('object', value='teapot')])
    response = cell.call('find_object')
    assert not response.success and "'teapot'" in response.message
    assert 'object-1' in response.message


def test_vector_of_other_weights_is_refused(cell, scene, tmp_path):
    cell.show(scene)
    assert cell.call('teach_object').success
    record = tmp_path / 'objects' / 'object-1.json'
    data = json.loads(record.read_text())
    data['weights_sha256'] = '0' * 64
    record.write_text(json.dumps(data))
    response = cell.call('find_object')
    assert not response.success
    assert 'teach' in response.message and '000000000000' in response.message


def test_stale_image_is_refused(cell, scene):
    cell.show(scene)
    cell.localizer.set_parameters([Parameter('max_image_age_s', value=0.0)])
    response = cell.call('teach_object')
    assert not response.success and 'arrived' in response.message
    assert '200x160 rgb8' in response.message and 'publisher(s)' in response.message


def test_tracking_publishes_every_new_frame(ros_context, executor, spin_until, call,
                                            tiny_model, scene, tmp_path):
    cell = Cell(ros_context, executor, spin_until, call, tiny_model, tmp_path / 'objects',
                confidence_threshold=0.0)
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.show(scene)
    assert cell.received['object_pixel'] == []  # no work on frames while not tracking
    cell.finder.set_parameters([Parameter('track', value=True)])
    for _ in range(3):
        cell.show(scene)
    assert spin_until(lambda: len(cell.received['object_pixel']) >= 2, timeout=10.0)
    cell.finder.set_parameters([Parameter('track', value=False)])
    spin_until(lambda: False, timeout=0.3)
    published = len(cell.received['object_pixel'])
    cell.show(scene)
    spin_until(lambda: False, timeout=0.3)
    assert len(cell.received['object_pixel']) == published


def test_the_precision_parameter_sets_the_backbone_arithmetic(ros_context, tmp_path):
    path = str(tmp_path / 'tiny.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2)
    overrides = [Parameter('weights', value=path),
                 Parameter('library_dir', value=str(tmp_path / 'objects'))]
    node = FinderNode(context=ros_context,
                      parameter_overrides=overrides + [Parameter('precision', value='float32')])
    try:
        assert node.model.precision == 'float32'
    finally:
        node.destroy_node()
    refusal = "precision must be one of auto, float32, bfloat16, not 'half'"
    with pytest.raises(StartupError, match=refusal):
        LocalizerNode(context=ros_context,
                      parameter_overrides=overrides + [Parameter('precision', value='half')])


def test_the_turns_parameter_picks_the_weights_files_rule(ros_context, tmp_path):
    path = str(tmp_path / 'tiny.pt')
    bank = FinderRule(colour_weight=0.6, turns=12, turn_prior=0.08)
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2, other_rules=[rule_record(2, bank, 0.25)])
    overrides = [Parameter('weights', value=path), Parameter('precision', value='float32'),
                 Parameter('library_dir', value=str(tmp_path / 'objects'))]
    node = FinderNode(context=ros_context,
                      parameter_overrides=overrides + [Parameter('turns', value=12)])
    try:
        assert node.model.rule == bank and node.model.threshold == 0.25
    finally:
        node.destroy_node()
    with pytest.raises(StartupError, match=r'no finder rule for 5 turns \(it has 1, 12\)'):
        LocalizerNode(context=ros_context,
                      parameter_overrides=overrides + [Parameter('turns', value=5)])


# Issue 17: no input brings a node down.

@pytest.mark.parametrize('width, height', [(0, 0), (1, 1), (2, 2), (10000, 1), (41, 300)])
def test_a_frame_smaller_than_the_receptive_field_is_refused_by_size(cell, scene, width,
                                                                     height):
    cell.show(np.zeros((height, width, 3), np.uint8))
    for service in ('teach_object', 'find_object'):
        response = cell.call(service)
        assert not response.success
    teach = cell.call('teach_object').message
    assert '%dx%d is too small: the model needs at least 42x42 px' % (width, height) in teach
    cell.show(scene)  # both nodes still serve
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])
    assert cell.call('find_object').success


def test_a_record_of_another_feature_length_is_refused_by_name(cell, scene, tmp_path):
    cell.show(scene)
    cell.localizer.set_parameters([Parameter('label', value='alpha')])
    assert cell.call('teach_object').success
    record = tmp_path / 'objects' / 'alpha.json'
    data = json.loads(record.read_text())
    data.update(feature_dim=10, feature=base64.b64encode(np.ones(10, '<f4').tobytes()).decode())
    record.write_text(json.dumps(data))
    for object_id in ('alpha', ''):
        cell.finder.set_parameters([Parameter('object', value=object_id)])
        response = cell.call('find_object')
        assert not response.success
        assert "'alpha' holds a feature of 10 values" in response.message
    cell.localizer.set_parameters([Parameter('label', value='')])
    assert cell.call('teach_object').success  # the finder still serves
    assert cell.call('find_object').message.startswith('object-1: ')


def test_a_corrupt_newest_record_is_named_and_no_older_object_is_used(cell, scene, tmp_path):
    cell.show(scene)
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])
    for label in ('alpha', 'beta'):
        cell.localizer.set_parameters([Parameter('label', value=label)])
        assert cell.call('teach_object').success
    (tmp_path / 'objects' / 'beta.json').write_text('{"format": "pointing')
    response = cell.call('find_object')
    assert not response.success
    assert "most recently taught object 'beta'" in response.message
    assert 'alpha' in response.message and 'found' not in response.message
    cell.finder.set_parameters([Parameter('object', value='alpha')])
    assert cell.call('find_object').message.startswith('alpha: found')


def test_find_says_which_object_it_chose_when_none_is_named(cell, scene):
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])
    assert 'the most recently taught object' in cell.call('find_object').message
    cell.finder.set_parameters([Parameter('object', value='object-1')])
    assert 'most recently' not in cell.call('find_object').message


@pytest.fixture(scope='module')
def handed_model(tmp_path_factory):
    """Return a tiny model whose weights ship a hand threshold no untrained score reaches."""
    path = str(tmp_path_factory.mktemp('weights') / 'handed.pt')
    save_weights(path, build_model(ModelConfig(width=0.125, min_channels=4)), SceneConfig(),
                 0.5, {}, views=2)
    write_threshold(path, 1e9, {})
    return PointingModel.load(path)


def test_teach_refuses_an_image_without_a_pointing_hand(ros_context, executor, spin_until,
                                                        call, handed_model, scene, tmp_path):
    cell = Cell(ros_context, executor, spin_until, call, handed_model, tmp_path / 'objects')
    cell.show(scene)
    response = cell.call('teach_object')
    assert not response.success
    assert response.message.startswith('no pointing hand seen in the latest image')
    assert 'point at the object with your hand in view' in response.message
    assert list((tmp_path / 'objects').iterdir()) == []
    # What the model saw is shown for a refusal too, nothing marked as taught.
    assert cell.spin_until(lambda: cell.received['localizer/attention'], timeout=5.0)
    assert cell.received['taught_object'] == []
    assert cell.localizer.get_parameter('hand_threshold').value == 1e9
    cell.localizer.set_parameters([Parameter('require_hand', value=False)])
    assert cell.call('teach_object').success


def test_the_hand_threshold_parameter_overrides_the_weights_files(
        ros_context, executor, spin_until, call, handed_model, scene, tmp_path):
    cell = Cell(ros_context, executor, spin_until, call, handed_model, tmp_path / 'objects')
    cell.show(scene)
    score = float(cell.call('teach_object').message.split('hand score ')[1].split(',')[0])
    cell.localizer.set_parameters([Parameter('hand_threshold', value=score + 1.0)])
    refused = cell.call('teach_object')
    assert not refused.success and 'needs %.1f' % (score + 1.0) in refused.message
    cell.localizer.set_parameters([Parameter('hand_threshold', value=score - 1.0)])
    assert cell.call('teach_object').success


def test_a_teach_with_its_attention_off_the_object_is_refused_and_nothing_stored(
        cell, scene, tmp_path):
    cell.show(scene)
    assert cell.localizer.get_parameter('max_attention_elsewhere').value == 1.0
    cell.localizer.set_parameters([Parameter('max_attention_elsewhere', value=0.0)])
    refused = cell.call('teach_object')
    assert not refused.success
    assert refused.message.startswith('the hand points between objects: ')
    assert '(at most 0 %): point again, straight at the object' in refused.message
    assert not (tmp_path / 'objects').exists() or not list((tmp_path / 'objects').iterdir())
    assert cell.spin_until(lambda: cell.received['localizer/attention'], timeout=5.0)
    assert not cell.received['taught_object']
    cell.localizer.set_parameters([Parameter('max_attention_elsewhere', value=1.0)])
    assert cell.call('teach_object').success


def test_a_teach_whose_object_lies_out_of_the_hands_reach_is_refused_and_nothing_stored(
        cell, scene, tmp_path):
    cell.show(scene)
    assert list(cell.localizer.get_parameter('hand_reach_px').value) == [0.0, 0.0]
    # A reach no object can lie in: every teach is out of it.
    cell.localizer.set_parameters([Parameter('hand_reach_px', value=[5000.0, 5001.0])])
    refused = cell.call('teach_object')
    assert not refused.success
    assert " px from the hand in the model's view, outside the 5000-5001 px a hand points " \
        'across' in refused.message and refused.message.endswith('and teach again')
    assert not (tmp_path / 'objects').exists() or not list((tmp_path / 'objects').iterdir())
    # A one-value reach is refused when set, and the one before stays.
    result = cell.localizer.set_parameters([Parameter('hand_reach_px', value=[1.0])])[0]
    assert not result.successful
    assert 'two distances, near and far' in result.reason and '[0.0, 0.0] turns' in result.reason
    assert list(cell.localizer.get_parameter('hand_reach_px').value) == [5000.0, 5001.0]
    cell.localizer.set_parameters([Parameter('hand_reach_px', value=[0.0, 5000.0])])
    assert cell.call('teach_object').success


def test_not_found_prints_confidence_and_threshold_apart(cell, scene):
    cell.show(scene)
    assert cell.call('teach_object').success
    cell.finder.set_parameters([Parameter('confidence_threshold', value=0.0)])
    found = cell.call('find_object').message
    confidence = float(found.split('confidence ')[1].split(';')[0])
    # Just above the confidence: equal at two decimals, and still not found. The confidence
    # shown is rounded, so the true one lies below confidence + 0.005, but may lie above
    # confidence + 0.004 (0.9845 shows as 0.98).
    cell.finder.set_parameters([Parameter('confidence_threshold',
                                          value=min(1.0, confidence + 0.005 - 1e-6))])
    message = cell.call('find_object').message
    shown = message.split('(confidence ')[1].split(')')[0].split(' is below the threshold ')
    assert len(shown) == 2 and shown[0] != shown[1], message


def test_an_explicit_automatic_looking_label_leaves_the_counter(cell, scene):
    cell.show(scene)
    cell.localizer.set_parameters([Parameter('label', value='object-0007')])
    assert cell.call('teach_object').message.startswith('object-0007: taught')
    cell.localizer.set_parameters([Parameter('label', value='')])
    assert cell.call('teach_object').message.startswith('object-1: taught')


def test_library_files_are_readable_by_other_users(cell, scene, tmp_path):
    cell.show(scene)
    assert cell.call('teach_object').success
    assert (tmp_path / 'objects').stat().st_mode & 0o777 == 0o755 & ~current_umask()
    for path in (tmp_path / 'objects').iterdir():
        assert path.stat().st_mode & 0o777 == 0o644 & ~current_umask(), path.name


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_the_library_is_listed_renamed_and_forgotten_over_ros(cell, scene, tiny_model,
                                                              tmp_path):
    cell.show(scene)
    for label in ('cup', 'mug'):
        cell.localizer.set_parameters([Parameter('label', value=label)])
        assert cell.call('teach_object').success
    (tmp_path / 'objects' / 'broken.json').write_text('{')
    listing = cell.call('library/list')
    assert listing.success
    listed = json.loads(listing.message)
    assert listed['library'] == str((tmp_path / 'objects').resolve())
    assert [entry['id'] for entry in listed['objects']] == ['cup', 'mug']
    cup = listed['objects'][0]
    assert cup['weights_sha256'] == tiny_model.weights_sha256 and cup['weights_match']
    assert cup['feature_dim'] == tiny_model.feature_dim and cup['taught_at']
    assert os.path.isfile(cup['exemplar']) and cup['exemplar'].endswith('.png')
    assert [problem['file'] for problem in listed['problems']] == ['broken.json']

    def manage(service, **parameters):
        cell.localizer.set_parameters([Parameter(k, value=v) for k, v in parameters.items()])
        return cell.call(service)

    assert manage('library/rename', library_object='cup', library_new_id='red_cup').message == \
        'red_cup: renamed from cup'
    refused = manage('library/rename', library_object='mug', library_new_id='red_cup')
    assert not refused.success and "'red_cup' exists already" in refused.message
    bad = manage('library/rename', library_object='mug', library_new_id='../mug')
    assert not bad.success and 'is not allowed' in bad.message
    assert manage('library/forget', library_object='mug').message == 'mug: forgotten'
    unknown = manage('library/forget', library_object='mug')
    assert not unknown.success and "no taught object 'mug'" in unknown.message
    assert 'red_cup' in unknown.message
    bad = manage('library/forget', library_object='../etc/passwd')
    teach_refusal = manage('teach_object', label='../etc/passwd')
    assert not bad.success and bad.message == teach_refusal.message
    empty = manage('library/forget', library_object='')
    assert not empty.success and 'set the library_object parameter' in empty.message
    listed = json.loads(cell.call('library/list').message)
    assert [entry['id'] for entry in listed['objects']] == ['red_cup']
    cell.finder.set_parameters([Parameter('object', value='red_cup'),
                                Parameter('confidence_threshold', value=0.0)])
    assert cell.call('find_object').message.startswith('red_cup: found')


# Issue 18: the table view and tracking at camera rate, with the shipped model.

@pytest.fixture(scope='module')
def shipped_model():
    """Return the shipped model in float32."""
    return PointingModel.load(precision='float32')


def stamp_of(index: int):
    """Return the stamp of frame ``index`` of a 30 fps camera started at t = 1000 s."""
    return Time(seconds=1000.0 + index / 30.0).to_msg()


def test_with_a_calibration_teach_and_track_run_on_the_table_view(
        ros_context, executor, spin_until, call, shipped_model, tmp_path):
    camera, lens = CAMERAS['tilted']
    scene = MovingScene(camera_calibration(camera, lens), 16.25, seed=2,
                        speed_mm_s=120.0, scene=shipped_model.scene)
    cell = Cell(ros_context, executor, spin_until, call, shipped_model, tmp_path / 'objects',
                track_full_search_s=30.0)
    states = []
    cell.client.create_subscription(String, 'finder/track_state', states.append, QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    cell.show(scene.frame(0, hand=True))
    # No calibration yet: on the raw frame, where the objects are not at the trained scale and
    # the hand's reach in the model's pixels does not hold.
    reach = cell.localizer.get_parameter('hand_reach_px')
    cell.localizer.set_parameters([Parameter('hand_reach_px', value=[0.0, 0.0])])
    assert cell.call('teach_object').success
    cell.localizer.set_parameters([reach])
    assert cell.spin_until(lambda: cell.received['localizer/attention'], timeout=5.0)
    assert image_to_array(cell.received['localizer/attention'][-1]).shape == (480, 640, 3)
    # The calibration appears: the next teach makes the table view from it.
    scene.calibration.save(tmp_path / 'calibration.yaml')
    cell.received['taught_object'].clear()
    response = cell.call('teach_object')
    assert response.success, response.message
    assert cell.spin_until(lambda: cell.received['taught_object'], timeout=5.0)
    taught = cell.received['taught_object'][0].point
    assert np.hypot(taught.x - scene.truth(0)[0], taught.y - scene.truth(0)[1]) < 4.0
    # Overlays show the model's view of the table, not the camera frame.
    assert cell.spin_until(lambda: len(cell.received['localizer/attention']) == 2, timeout=5.0)
    overlay = image_to_array(cell.received['localizer/attention'][-1])
    assert overlay.shape[:2] == (scene.view.size[1], scene.view.size[0])

    # find_object, then track: the track starts from the find's answer, with a window.
    cell.show(scene.frame(0), stamp=stamp_of(0))
    assert cell.call('find_object').success
    assert cell.spin_until(lambda: cell.received['finder/attention'], timeout=5.0)
    assert image_to_array(cell.received['finder/attention'][-1]).shape[:2] == (
        scene.view.size[1], scene.view.size[0])
    cell.received['finder/attention'].clear()
    # A live camera keeps publishing: without the frame again, a find slowed by a loaded
    # machine leaves the track's latest image older than its staleness limit, and it pauses.
    cell.show(scene.frame(0), stamp=stamp_of(0))
    cell.finder.set_parameters([Parameter('track', value=True)])
    assert cell.spin_until(lambda: cell.received['finder/attention'], timeout=5.0)
    assert image_to_array(cell.received['finder/attention'][0]).shape[:2] == (158, 158)
    for index in range(1, 61):
        msg = array_to_image(scene.frame(index), 'rgb8')
        msg.header.stamp = stamp_of(index)
        cell.camera.publish(msg)
        spin_until(lambda: False, timeout=1 / 30)
    spin_until(lambda: False, timeout=1.0)
    stamps = {(stamp_of(index).sec, stamp_of(index).nanosec): index for index in range(61)}
    tracked = [(stamps[(msg.header.stamp.sec, msg.header.stamp.nanosec)], msg.point)
               for msg in cell.received['object_pixel']]
    assert len(tracked) >= 10, 'only %d of 60 frames tracked' % len(tracked)
    for index, point in tracked:
        truth = scene.truth(index)
        assert np.hypot(point.x - truth[0], point.y - truth[1]) < 4.0, index
    assert [state.data.split()[0] for state in states][-1] == 'found'
    cell.finder.set_parameters([Parameter('track', value=False)])
    assert spin_until(lambda: states[-1].data == 'off', timeout=5.0)
