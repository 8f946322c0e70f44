"""A QUEST+ procedure too large to run is refused when its design loads, with its place."""

from __future__ import annotations

import pytest
from perceptlab.analysis.adaptive.quest import MAX_TABLE
from perceptlab.server.design.choice import QUEST_TABLE_MAX
from perceptlab.server.design.loading import DesignError, load_design

DESIGN = """\
slug: quest-size
title: QUEST+ size
trial: choice
adaptive:
  procedures:
    - name: q
      method: quest
      parameter: duration_frames
      grid: {{from: 1, to: 200, step: {step}}}
      alternatives:
        - {{name: shorter, offset: -1, make: {{model: blink}}}}
        - {{name: longer, offset: 1, make: {{model: blink}}}}
      yes_when: shorter
      thresholds: {{from: 1, to: 200, step: {step}}}
      slopes: [0.5, 1, 2]
      stop: {{trials: 20}}
"""


def test_the_design_and_the_analysis_share_the_limit():
    assert QUEST_TABLE_MAX == MAX_TABLE


def test_a_quest_table_too_large_is_refused_at_its_line(tmp_path):
    path = tmp_path / "quest-size.yaml"
    path.write_text(DESIGN.format(step=0.1))  # 1991 x 1991 x 3 = 11.9 million combinations
    with pytest.raises(DesignError) as caught:
        load_design(path, check_files=False)
    text = str(caught.value)
    assert "more than 2000000" in text and "11892243" in text
    assert f"{path}:6:" in text  # the procedure's line (adaptive.procedures.0)


def test_a_quest_table_within_the_limit_loads(tmp_path):
    path = tmp_path / "quest-size.yaml"
    path.write_text(DESIGN.format(step=1))  # 200 x 200 x 3 = 120,000
    assert load_design(path, check_files=False).design.adaptive.procedures[0].method == "quest"
