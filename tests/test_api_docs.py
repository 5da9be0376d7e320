"""The API reference (`make docs`) builds from the docstrings, so it stays in step with the
code: pdoc imports every module, and the pages of the public entry points are there."""

import subprocess
import sys


def test_api_reference_builds_with_the_entry_points(tmp_path):
    subprocess.run([sys.executable, "-m", "pdoc", "covering", "-o", str(tmp_path)],
                   check=True, capture_output=True, text=True)
    pages = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.html")}
    for page in ("covering.html", "covering/wrappers.html", "covering/gym_discovery.html",
                 "covering/saved_options.html", "covering/options.html",
                 "covering/eigenfunction.html", "covering/envs.html", "covering/sb3.html"):
        assert page in pages, page
    wrapper = (tmp_path / "covering" / "wrappers.html").read_text()
    assert "OptionsWrapper" in wrapper and "action_masks" in wrapper
