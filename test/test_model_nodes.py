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

import json

from geometry_msgs.msg import PointStamped
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from pointing_teach.library import ObjectLibrary
from pointing_teach.nodes.finder_node import FinderNode
from pointing_teach.nodes.image_codec import array_to_image, image_to_array
from pointing_teach.nodes.localizer_node import LocalizerNode
from pointing_teach.nodes.runtime import StartupError
from pointing_teach.vision.model import build_model, ModelConfig
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.weights_io import save_weights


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
        library = Parameter('library_dir', value=str(library_dir))
        self.localizer = LocalizerNode(model=model, context=context,
                                       parameter_overrides=[library])
        self.finder = FinderNode(model=model, context=context, parameter_overrides=[library] + [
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

    def show(self, rgb: np.ndarray, frame_id: str = 'camera_optical') -> None:
        """Publish a frame and wait until both nodes hold it."""
        msg = array_to_image(rgb, 'rgb8')
        msg.header.frame_id = frame_id
        msg.header.stamp = self.client.get_clock().now().to_msg()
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
    cell.finder.set_parameters([Parameter('track', value=True)])
    for _ in range(3):
        cell.show(scene)
    assert spin_until(lambda: len(cell.received['object_pixel']) >= 2, timeout=10.0)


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
