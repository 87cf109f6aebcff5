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

"""Teach and find at inference: mirrored views, candidates, colours and pixels, weights files."""

import numpy as np
import pytest
import torch

from pointing_teach.vision.colours import BINS as COLOUR_BINS, colour_histograms
from pointing_teach.vision.inference import PointingModel
from pointing_teach.vision.model import (build_model, CELL_OFFSET, feature_size, ModelConfig,
                                         STRIDE)
from pointing_teach.vision.scenes import SceneConfig
from pointing_teach.vision.patches import (object_patches, patch_correlation,
                                           RADIUS_PX as PATCH_RADIUS_PX, turned_squares)
from pointing_teach.vision.views import (candidate_peaks, check_views, find_views, FinderRule,
                                         mirrored, MIRRORS, SIZE_RANGE, symmetric_crop,
                                         taught_pixels_correlation, teach_views, TURN_CROP_PX,
                                         turned_features, TURNED_PATCH_RADIUS_PX, unmirrored)
from pointing_teach.vision.weights_io import save_weights

TINY = ModelConfig(width=0.0625, min_channels=4)


@pytest.mark.parametrize('size', [42, 43, 44, 45, 158, 159, 160, 161, 480, 640])
def test_the_crop_keeps_the_map_and_lines_mirrored_cells_up(size) -> None:
    cropped = symmetric_crop(torch.zeros(1, 3, size, size)).shape[-1]
    assert cropped % 4 == 2 and size - 4 < cropped <= size
    cells = feature_size(size)
    assert feature_size(cropped) == cells
    centres = np.arange(cells) * STRIDE + CELL_OFFSET
    # Mirroring the cropped image takes pixel x to cropped - x: cell j lands on cell w-1-j.
    assert np.allclose(cropped - centres, centres[::-1])


def test_unmirrored_undoes_mirrored_for_every_view() -> None:
    images = torch.rand(2, 3, 5, 7)
    stack = mirrored(images, len(MIRRORS))
    assert stack.shape == (8, 3, 5, 7)
    assert torch.equal(stack[2:4], images.flip(-1, -2))
    for view in unmirrored(stack, len(MIRRORS)):
        assert torch.equal(view, images)


@pytest.mark.parametrize('views', [0, 5, 1.5, '2'])
def test_a_bad_view_count_is_refused(views) -> None:
    with pytest.raises(ValueError, match='views must be an integer from 1 to 4'):
        check_views(views)


def test_one_view_teaches_as_the_network_does() -> None:
    torch.manual_seed(0)
    net = build_model(TINY).eval()
    images = torch.rand(2, 3, 158, 158)
    with torch.inference_mode():
        plain, viewed = net.teach(images), teach_views(net, images, 1)
        two = teach_views(net, images, 2)
    assert torch.allclose(plain['attention'], viewed['attention'], atol=1e-6)
    assert torch.allclose(plain['peak_xy'], viewed['peak_xy'], atol=1e-3)
    assert torch.equal(plain['feature'], viewed['feature'])
    dim = net.feature_dim
    assert two['feature'].shape == (2, 2 * dim)
    assert torch.allclose(two['feature'][:, :dim], plain['feature'], atol=1e-6)  # view 0 first


@pytest.mark.parametrize('views', [1, 2, 4])
def test_a_feature_taken_from_the_search_image_is_found_where_it_was_taken(views) -> None:
    torch.manual_seed(1)
    net = build_model(TINY).eval()
    image = torch.rand(1, 3, 98, 118)
    row, col = 5, 9
    with torch.inference_mode():
        maps = net.backbone(mirrored(symmetric_crop(image), views))
        # Each view's feature is the mirrored map's value at the same scene cell.
        per_view = unmirrored(maps, views)[:, 0, :, row, col]
        found = find_views(net, image, {'feature': per_view.reshape(1, -1)}, views)
    assert found['response'].shape == (1, feature_size(98), feature_size(118))
    assert float(found['response'][0, row, col]) == pytest.approx(1.0, abs=1e-5)
    assert float(found['response'].max()) <= 1.0 + 1e-5
    assert found['peak_xy'][0].tolist() == pytest.approx(
        [col * STRIDE + CELL_OFFSET, row * STRIDE + CELL_OFFSET], abs=STRIDE / 2)


def test_weights_carry_their_matching_rule_and_older_files_read_as_one_view_without_colours(
        tmp_path) -> None:
    net = build_model(TINY).eval()
    two = str(tmp_path / 'two.pt')
    rule = FinderRule(colour_weight=0.6, patch_weight=0.5, max_scale=1.25)
    save_weights(two, net, SceneConfig(), 0.5, {}, views=2, rule=rule)
    model = PointingModel.load(two)
    assert model.views == 2 and model.rule == rule
    appearance = COLOUR_BINS ** 3 + 3 * (2 * PATCH_RADIUS_PX + 1) ** 2
    assert model.feature_dim == 2 * net.feature_dim + appearance
    assert PointingModel.load(two, views=4).feature_dim == 4 * net.feature_dim + appearance
    older = str(tmp_path / 'older.pt')
    save_weights(older, net, SceneConfig(), 0.5, {})
    stored = torch.load(older, weights_only=True)
    del stored['views'], stored['colour_weight'], stored['patch_weight'], stored['max_scale']
    del stored['turns']
    torch.save(stored, older)
    model = PointingModel.load(older)
    assert model.views == 1 and model.rule == FinderRule()


def test_a_rule_with_turns_stores_a_feature_per_view_and_turn_and_the_larger_pixels(
        tmp_path) -> None:
    torch.manual_seed(0)
    net = build_model(TINY).eval()
    path = str(tmp_path / 'turns.pt')
    rule = FinderRule(colour_weight=0.6, patch_weight=1.0, max_scale=1.36, turns=12)
    save_weights(path, net, SceneConfig(), 0.5, {}, views=2, rule=rule)
    model = PointingModel.load(path)
    assert model.rule == rule and isinstance(model.rule.turns, int)
    side = 2 * TURNED_PATCH_RADIUS_PX + 1
    assert model.feature_dim == 2 * 12 * net.feature_dim + COLOUR_BINS ** 3 + 3 * side ** 2
    frame = np.random.default_rng(0).integers(0, 256, (158, 158, 3), dtype=np.uint8)
    taught = model.teach(frame)
    assert taught.feature.shape == (model.feature_dim,)
    found = model.find(np.rot90(frame).copy(), taught.feature)
    assert 0.0 <= found.confidence <= 1.0


def test_a_turn_count_must_be_a_whole_number() -> None:
    for value in (0, 2.0, '12'):
        with pytest.raises(ValueError, match='turns must be an integer >= 1'):
            FinderRule(turns=value)


def test_the_turn_table_reuses_the_turns_the_views_show() -> None:
    torch.manual_seed(4)
    net = build_model(TINY).eval()
    images = torch.rand(2, 3, 158, 158)
    with torch.inference_mode():
        views = teach_views(net, images, 2)['feature'].view(2, 2, -1)
        table = teach_views(net, images, 2, FinderRule(turns=4))['feature'].view(2, 2, 4, -1)
    # Row (view v, turn k) is the object turned by 90 k + 180 v degrees.
    assert torch.equal(table[:, 0, 0], views[:, 0]) and torch.equal(table[:, 1, 0], views[:, 1])
    assert torch.equal(table[:, 0, 2], views[:, 1]) and torch.equal(table[:, 1, 2], views[:, 0])
    assert torch.equal(table[:, 0, 1], table[:, 1, 3]) and torch.equal(table[:, 0, 3],
                                                                       table[:, 1, 1])
    assert not torch.allclose(table[:, 0, 1], table[:, 0, 0])
    with pytest.raises(ValueError, match='1 or 2 views'):
        teach_views(net, images, 4, FinderRule(turns=4))


def test_a_bank_of_sizes_is_one_first_then_ascending_and_odd() -> None:
    rule = FinderRule(turns=4, sizes=3, size_prior=0.05)
    assert rule.size_ratios().tolist() == pytest.approx([1.0, 1.0 / SIZE_RANGE, SIZE_RANGE])
    degrees, ratios = rule.bank()
    assert degrees.tolist() == [0.0, 90.0, 180.0, 270.0] * 3
    assert ratios.tolist() == pytest.approx([1.0] * 4 + [1.0 / SIZE_RANGE] * 4 +
                                            [SIZE_RANGE] * 4)
    prior = rule.bank_prior()
    assert prior[0] == 0.0 and prior[4] == pytest.approx(0.05) and prior[10] == pytest.approx(
        0.05 + rule.turn_prior)
    assert rule.bank_rows == 12 and rule.banked and not FinderRule().banked
    assert rule.describe_bank() == '4 turns x 3 sizes'
    assert FinderRule(sizes=5).size_ratios()[1:].tolist() == pytest.approx(
        [SIZE_RANGE ** -1, SIZE_RANGE ** -0.5, SIZE_RANGE ** 0.5, SIZE_RANGE])
    for value in (0, 2, 3.0):
        with pytest.raises(ValueError, match='sizes must be an odd integer'):
            FinderRule(sizes=value)


def test_a_magnified_square_samples_the_image_closer_together() -> None:
    ramp = (torch.arange(158, dtype=torch.float32) + 0.5) / 158.0  # pixel centres' x / width
    image = ramp.expand(1, 3, 158, 158).contiguous()
    centre = torch.tensor([[[79.0, 79.0]]])
    for scale in (0.625, 1.0, 1.6):
        square = turned_squares(image, centre, torch.zeros(1, 1), 21, torch.tensor([[scale]]))
        columns = 79.0 + (torch.arange(21) + 0.5 - 10.5) / scale
        assert torch.allclose(square[0, 0, 0, 10], columns / 158.0, atol=1e-5)


def test_the_bank_keeps_the_turn_table_at_size_one_and_magnifies_the_rest() -> None:
    torch.manual_seed(4)
    net = build_model(TINY).eval()
    images = torch.rand(2, 3, 158, 158)
    with torch.inference_mode():
        turns = teach_views(net, images, 2, FinderRule(turns=4))
        bank = teach_views(net, images, 2, FinderRule(turns=4, sizes=3))
        table = bank['feature'].view(2, 2, 12, -1)
        large = turned_features(net, images, bank['peak_xy'], bank['attention'],
                                torch.tensor([90.0]), SIZE_RANGE)
    assert torch.equal(table[:, :, :4], turns['feature'].view(2, 2, 4, -1))
    assert torch.allclose(table[:, 0, 9], large[:, 0], atol=1e-5)  # size 1.6, turn 90
    assert torch.allclose(table[:, 1, 11], large[:, 0], atol=1e-5)  # view 1 at 270 + 180
    assert not torch.allclose(table[:, 0, 5], table[:, 0, 1])
    assert bank['patch'].shape[-1] == 2 * TURNED_PATCH_RADIUS_PX + 1


def test_a_model_with_sizes_teaches_and_finds_through_its_weights_file(tmp_path) -> None:
    torch.manual_seed(0)
    net = build_model(TINY).eval()
    path = str(tmp_path / 'sizes.pt')
    rule = FinderRule(colour_weight=0.6, patch_weight=1.0, max_scale=1.36, turns=4, sizes=3,
                      size_prior=0.05, turn_prior=0.08)
    save_weights(path, net, SceneConfig(), 0.5, {}, views=2, rule=rule)
    model = PointingModel.load(path)
    assert model.rule == rule
    side = 2 * TURNED_PATCH_RADIUS_PX + 1
    assert model.feature_dim == 2 * 12 * net.feature_dim + COLOUR_BINS ** 3 + 3 * side ** 2
    frame = np.random.default_rng(0).integers(0, 256, (158, 158, 3), dtype=np.uint8)
    taught = model.teach(frame)
    assert taught.feature.shape == (model.feature_dim,)
    assert 0.0 <= model.find(frame[::-1].copy(), taught.feature).confidence <= 1.0


def test_a_turned_feature_is_the_networks_feature_of_the_turned_crop() -> None:
    torch.manual_seed(5)
    net = build_model(TINY).eval()
    images = torch.rand(1, 3, 158, 158)
    row, col = 15, 14  # the cell centred on pixel (77, 81)
    point = torch.tensor([[col * STRIDE + CELL_OFFSET, row * STRIDE + CELL_OFFSET]])
    attention = torch.zeros(1, feature_size(158), feature_size(158))
    attention[0, row, col] = 1.0
    half = TURN_CROP_PX // 2
    x, y = int(point[0, 0]), int(point[0, 1])
    crop = images[..., y - half:y + half, x - half:x + half]
    with torch.inference_mode():
        turned = turned_features(net, images, point, attention, torch.tensor([90.0]))
        # Clockwise on screen: torch.rot90 by -1 over (rows, columns).
        expected = net.backbone(torch.rot90(crop, -1, (-2, -1)))[:, :, 3, 3]
    assert torch.allclose(turned[:, 0], expected, atol=1e-4)


def test_the_taught_pixels_are_turned_by_the_candidates_turn() -> None:
    image = torch.full((1, 3, 98, 98), 0.5)
    image[0, :, 40:60, 40:45] = 0.1  # an L: a bar down the left, a foot to the right
    image[0, :, 55:60, 40:60] = 0.1
    patch = object_patches(image, torch.tensor([[50.0, 50.0]]), TURNED_PATCH_RADIUS_PX)
    quarter = torch.rot90(image, -1, (-2, -1))  # the L turned clockwise about (49, 49)
    point = torch.tensor([[[48.0, 50.0]]])
    rule = FinderRule(patch_weight=1.0, turns=4)
    turned = taught_pixels_correlation(quarter, point, patch, torch.tensor([[1]]), rule)
    unturned = taught_pixels_correlation(quarter, point, patch, torch.tensor([[0]]), rule)
    assert float(turned) == pytest.approx(1.0, abs=0.02) and float(unturned) < 0.8
    plain = patch_correlation(image, point, object_patches(image, torch.tensor([[50.0, 50.0]])))
    assert float(taught_pixels_correlation(image, point, patch, torch.tensor([[0]]), rule)
                 ) == pytest.approx(float(plain), abs=1e-4)


@pytest.mark.parametrize('field, value', [('colour_weight', -0.1), ('patch_weight', float('nan')),
                                          ('patch_weight', '1'), ('max_scale', 0.9),
                                          ('turn_prior', -0.1)])
def test_a_bad_finder_rule_is_refused_with_its_field(field, value) -> None:
    with pytest.raises(ValueError, match='%s must be a finite number' % field):
        FinderRule(**{field: value})


def test_candidates_are_the_best_separated_local_maxima() -> None:
    similarity = torch.zeros(1, 12, 12)
    similarity[0, 2, 2], similarity[0, 2, 4] = 0.9, 0.8  # 0.8 lies within 3 cells of 0.9
    similarity[0, 9, 9], similarity[0, 2, 9] = 0.7, 0.5
    values, cells = candidate_peaks(similarity, count=3, separation=3)
    assert values[0].tolist() == pytest.approx([0.9, 0.7, 0.5])
    assert cells[0].tolist() == [2 * 12 + 2, 9 * 12 + 9, 2 * 12 + 9]
    values, _ = candidate_peaks(torch.arange(25.0).view(1, 5, 5), count=2)
    assert values[0].tolist() == [24.0, float('-inf')]  # a ramp has one maximum


def two_squares(first: tuple, second: tuple) -> torch.Tensor:
    """A grey 98 x 158 image with 24 px squares of two colours, centred on (30, 30), (120, 30)."""
    image = torch.full((1, 3, 98, 158), 0.5)
    image[0, :, 18:42, 18:42] = torch.tensor(first)[:, None, None]
    image[0, :, 18:42, 108:132] = torch.tensor(second)[:, None, None]
    return image


def test_colours_move_the_answer_to_the_candidate_of_the_taught_colour() -> None:
    torch.manual_seed(2)
    net = build_model(TINY).eval()
    image = two_squares((0.9, 0.1, 0.1), (0.1, 0.2, 0.9))
    with torch.inference_mode():
        # The network's feature of the red square, the colours of the blue one.
        feature = net.backbone(symmetric_crop(image))[:, :, 2, 2]
        blue = colour_histograms(image, torch.tensor([[[120.0, 30.0]]]))[:, 0]
        taught = {'feature': feature, 'colour': blue}
        plain = find_views(net, image, taught, 1)
        coloured = find_views(net, image, taught, 1, FinderRule(colour_weight=10.0))
        _, cells = candidate_peaks(plain['response'])
        # Its colours match fully: the blue square's score is (its similarity + 10) / 11.
        expected = net.presence_of((plain['response'].flatten(1)[:, cells[0, 1]] + 10.0) / 11)
    assert plain['peak_xy'][0].tolist() == pytest.approx([30.0, 30.0], abs=8.0)
    assert coloured['peak_xy'][0].tolist() == pytest.approx([120.0, 30.0], abs=8.0)
    assert float(coloured['presence'][0]) == pytest.approx(float(expected[0]), abs=1e-4)


def test_pixels_move_the_answer_to_the_candidate_of_the_taught_pattern() -> None:
    torch.manual_seed(3)
    net = build_model(TINY).eval()
    # Two squares of one colour: the left one plain, the right one with a dark cross.
    image = two_squares((0.9, 0.1, 0.1), (0.9, 0.1, 0.1))
    image[0, :, 28:32, 108:132] = 0.1
    image[0, :, 18:42, 118:122] = 0.1
    with torch.inference_mode():
        feature = net.backbone(symmetric_crop(image))[:, :, 2, 2]  # the plain square's
        crossed = object_patches(image, torch.tensor([[120.0, 30.0]]))
        taught = {'feature': feature, 'patch': crossed}
        plain = find_views(net, image, taught, 1)
        pixels = find_views(net, image, taught, 1, FinderRule(patch_weight=10.0))
    assert plain['peak_xy'][0].tolist() == pytest.approx([30.0, 30.0], abs=8.0)
    assert pixels['peak_xy'][0].tolist() == pytest.approx([120.0, 30.0], abs=8.0)


def test_a_turned_row_must_beat_the_taught_one_by_the_turn_prior() -> None:
    torch.manual_seed(6)
    net = build_model(TINY).eval()
    image = torch.rand(1, 3, 98, 118)
    with torch.inference_mode():
        maps = net.backbone(symmetric_crop(image))
        rows = torch.stack([maps[0, :, 2, 3], maps[0, :, 8, 10]])  # as taught, half turned
        taught = {'feature': rows.reshape(1, -1)}
        found = find_views(net, image, taught, 1, FinderRule(turns=2, turn_prior=0.3))
        plain = find_views(net, image, {'feature': rows[:1]}, 1)
    response = found['response'][0]
    assert float(response[2, 3]) == pytest.approx(1.0, abs=1e-5)
    # The half-turned row's own cell scores 1 - 0.3 unless the taught row does better there.
    expected = max(float(plain['response'][0, 8, 10]), 0.7)
    assert float(response[8, 10]) == pytest.approx(expected, abs=1e-5)
