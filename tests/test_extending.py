"""docs/extending.md's recipes, followed as written: every `python` block, in order, in one
namespace (an assertion in a block that fails fails this test), with the example plugin
package importable as the page says."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "extending.md"


def test_the_recipes_of_docs_extending_work_as_written(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "tartarus-example-plugins"))
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) == 4  # a policy, a task, a learner, a body
    namespace: dict = {"__name__": "docs_extending"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/extending.md block {i + 1}", "exec"), namespace)  # noqa: S102
