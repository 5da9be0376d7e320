"""The README's quickstart runs as written, at a smaller learning budget (slow: it discovers
MountainCar's options, about a minute; `pytest -m slow`)."""

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
README = Path(__file__).parents[1] / "README.md"


def quickstart() -> str:
    section = README.read_text().split("## Options for your own environment", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_quickstart_discovers_options_and_learns_over_them():
    pytest.importorskip("stable_baselines3")
    code = quickstart()
    assert ".learn(50_000)" in code
    scope: dict = {}
    exec(code.replace(".learn(50_000)", ".learn(300)"), scope)    # noqa: S102 (our README)
    assert len(scope["options"]) == 3
    assert scope["env"].action_space.n == 6
