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

"""A learned score of the finder's candidates (beyond the paper; ``FinderRule.scorer``).

The finder's fixed score (s + w_c i + w_p c) / (1 + w_c + w_p) weighs the similarity, the
colours and the pixels alike under every condition, so a blurred, dim or resized object scores
like an absent one (docs/vision.md, "Robustness"). A scorer is a small network, fitted on
training-split pairs whose search objects are changed (:class:`.conditions.TrainingChanges`),
that maps each candidate's evidence (``CANDIDATE_EVIDENCE``) to one logit; find answers with
the candidate of the highest logit, and its sigmoid is the presence.

It is fitted listwise: a softmax over a pair's candidates and one more logit that stands for
"none of them" (the answer for an absent scene, or where no candidate is the target), then
folded into the output bias so that the best candidate's logit less that one is what the
sigmoid reads. Its parameters are a flat tuple of floats (:func:`scorer_size`), so a weights
file keeps them as plain values.
"""

import math
from typing import Sequence, Tuple

import torch
import torch.nn.functional as F

# Each candidate's evidence, in the order of the last axis of the scorer's input.
CANDIDATE_EVIDENCE = (
    'similarity',  # s: the best bank row's cosine at the cell, less that row's prior
    'colour',      # i: the colour histograms' intersection
    'pixels',      # c: the taught pixels' best correlation
    'as_taught',   # the cosine of the row as taught (no turn, size 1) at the same cell
    'map_mean',    # the mean of s over the map: how much like the object the whole scene is
    'row_prior',   # the winning row's prior: how far turned or resized the match is
)
HIDDEN = 8
FIT_STEPS = 1500
FIT_LR = 0.02
FIT_L2 = 1e-3


def scorer_size(evidence: int = len(CANDIDATE_EVIDENCE), hidden: int = HIDDEN) -> int:
    """Return how many floats a scorer has: input mean and scale, two layers."""
    return 2 * evidence + hidden * evidence + hidden + hidden + 1


def _unpack(parameters: torch.Tensor, evidence: int
            ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor,
                       torch.Tensor]:
    """Split a flat (scorer_size,) tensor into mean, scale, w1 (H, E), b1, w2 (H,), b2."""
    hidden = (parameters.numel() - 2 * evidence - 1) // (evidence + 2)
    sizes = [evidence, evidence, hidden * evidence, hidden, hidden, 1]
    mean, scale, w1, b1, w2, b2 = torch.split(parameters, sizes)
    return mean, scale, w1.view(hidden, evidence), b1, w2, b2


def score_candidates(evidence: torch.Tensor, parameters: Sequence[float]) -> torch.Tensor:
    """Return (B, K) logits for the candidates' evidence (B, K, E); -inf stays -inf.

    A candidate whose similarity is -inf (the map had fewer local maxima) gets -inf.
    """
    flat = torch.as_tensor(parameters, dtype=evidence.dtype, device=evidence.device)
    mean, scale, w1, b1, w2, b2 = _unpack(flat, evidence.shape[-1])
    valid = torch.isfinite(evidence).all(-1)
    normalised = (torch.where(valid[..., None], evidence, mean) - mean) / scale
    logits = F.elu(normalised @ w1.T + b1) @ w2 + b2
    return torch.where(valid, logits, logits.new_tensor(-math.inf))


def fit_scorer(evidence: torch.Tensor, answers: torch.Tensor, hidden: int = HIDDEN,
               steps: int = FIT_STEPS, seed: int = 0) -> Tuple[float, ...]:
    """Return the parameters of a scorer fitted to evidence (N, K, E) and answers (N,).

    ``answers`` holds, per pair, the index of the candidate that is the target, or K where
    none is (an absent scene, or a target the candidates missed). Deterministic for a seed.
    """
    count, candidates, width = evidence.shape
    if answers.shape != (count,) or bool(((answers < 0) | (answers > candidates)).any()):
        raise ValueError('answers must be (N,) candidate indices 0..%d, K meaning none'
                         % candidates)
    valid = torch.isfinite(evidence).all(-1)
    usable = evidence[valid]
    mean = usable.mean(0)
    scale = usable.std(0).clamp(min=1e-6)
    normalised = (torch.where(valid[..., None], evidence, mean) - mean) / scale
    generator = torch.Generator().manual_seed(seed)
    w1 = (torch.randn(hidden, width, generator=generator) / math.sqrt(width)).requires_grad_()
    w2 = (torch.randn(hidden, generator=generator) / math.sqrt(hidden)).requires_grad_()
    b1 = torch.zeros(hidden, requires_grad=True)
    b2 = torch.zeros(1, requires_grad=True)
    none = torch.zeros(1, requires_grad=True)
    optimiser = torch.optim.Adam([w1, b1, w2, b2, none], lr=FIT_LR)
    for _ in range(steps):
        logits = F.elu(normalised @ w1.T + b1) @ w2 + b2
        logits = torch.where(valid, logits, logits.new_tensor(-30.0))
        listwise = torch.cat([logits, none.expand(count, 1)], 1)
        loss = F.cross_entropy(listwise, answers) + FIT_L2 * (
            w1.square().sum() + w2.square().sum())
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    with torch.no_grad():
        flat = torch.cat([mean, scale, w1.flatten(), b1, w2, b2 - none])
    return tuple(float(value) for value in flat)
