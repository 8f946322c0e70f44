"""Item 3: the synthetic recordings match the thesis's numbers and the smile model keeps their
multiple peaks (Table 3.3; Ch4 §4.2: 25 SD smiles, ten components for 98 %, §4.4)."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.models.recordings import smile_data
from perceptlab.stimuli.models.smiles import mouth_corner_speeds, smile_weight, spatial_nonlinearity
from perceptlab.stimuli.models.synthetic_smiles import TABLE_3_3
from perceptlab.stimuli.pipeline.smile_clip import smile_model
from scipy.signal import find_peaks


def _measures(s) -> tuple[float, float, float, float]:
    names = list(s.vertex_names)
    sp = mouth_corner_speeds(s.vertices, s.fps, names.index("mouth_r"), names.index("mouth_l"))
    return len(s.vertices) / s.fps, spatial_nonlinearity(s.vertices), sp["right"], sp["left"]


@pytest.mark.parametrize("smile", sorted(TABLE_3_3))
def test_the_twelve_ch3_smiles_have_their_table_3_3_row(smile: str) -> None:
    rec = next(s for s in smile_data() if s.smile == smile)
    duration, nonlinearity, right, left = _measures(rec)
    want = TABLE_3_3[smile]  # thesis Table 3.3: duration s, nonlinearity mm, speeds mm/s
    assert duration == pytest.approx(want[0], abs=1 / 120)  # one frame at 120 fps
    assert nonlinearity == pytest.approx(want[1], abs=0.01)
    assert right == pytest.approx(want[2], rel=0.01) and left == pytest.approx(want[3], rel=0.01)


def test_every_smile_within_the_thesis_ranges() -> None:
    smiles = smile_data()
    counts = {(a, k): 0 for a in ("SD", "KB") for k in ("spontaneous", "posed")}
    for s in smiles:
        counts[s.actor, s.smile_type] += 1
        duration, nonlinearity, right, left = _measures(s)
        assert 0.78 - 0.01 <= min(right, left) and max(right, left) <= 9.33 + 0.01  # Table 3.3
        assert 0.05 < nonlinearity < 1.2
        if (s.actor, s.smile_type) == ("SD", "posed"):
            assert 1.70 - 0.01 <= duration <= 2.10 + 0.01
    # Ch4 §4.2: 25 spontaneous smiles of SD for the model; Ch3 §3.2.3: three of each for KB.
    assert counts == {
        ("SD", "spontaneous"): 25,
        ("SD", "posed"): 3,
        ("KB", "spontaneous"): 3,
        ("KB", "posed"): 3,
    }


def test_the_smile_model_has_the_thesis_component_count_and_keeps_multiple_peaks() -> None:
    model = smile_model("SD")
    # Ch4 §4.2.1: "the first ten principal components accounting for 98% variance".
    assert model.n_components == 10
    assert np.cumsum(model.explained)[9] >= 0.98 > np.cumsum(model.explained)[8]
    peaks = []
    for sample in range(1, 13):  # the twelve samples of Ch4 Exp2 (Figure 4.8)
        w, _ = smile_weight(model, "model", sample, 30.0)
        e, _ = smile_weight(model, "ease", sample, 30.0)
        peaks.append(len(find_peaks(w, prominence=0.05)[0]))
        assert len(find_peaks(e, prominence=0.01)[0]) == 1  # ease: smooth, one peak
    # §4.4: the model "preserves ... multiple smile peaks"; the ease curves do not. A peak here
    # rises at least 5 % of the smile's amplitude above its surroundings.
    assert sum(k >= 2 for k in peaks) >= 10 and np.mean(peaks) >= 2
