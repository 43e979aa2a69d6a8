"""analysis/page.py: the pages a replay and the live dashboard are served as."""

import json

from tartarus_py.analysis.page import scene_json


def test_scene_json_cannot_end_or_swallow_its_script_element():
    sc = {"meta": {"label": "<!--<script>", "x": "</script><b>"}, "n": [1, 2]}
    text = scene_json(sc)
    assert "<" not in text and json.loads(text) == sc
    assert "</script>" in json.dumps(sc)  # what the plain encoding would have let through
