"""The HTML report's frequency-response section (studies.html_report.response_section): shown when the job
folder holds a response run, absent otherwise, self-contained."""

from __future__ import annotations

import base64
import re

from dynamics.gearbox import load_gearbox
from studies.html_report import RESPONSE_FOLDER, markdown_to_html, response_section
from studies.response import frequency_response


def test_the_section_shows_a_response_run_of_the_job_folder(tmp_path):
    (tmp_path / "report.md").write_text("# Job\n\ntext\n")
    assert response_section(tmp_path) == ""
    assert "frequency-response" not in markdown_to_html(tmp_path / "report.md")
    frequency_response(load_gearbox("examples/simple_planetary.toml"), 100.0, 3000.0, 3100.0, n_speeds=2,
                       mode="sweep", out_dir=tmp_path / RESPONSE_FOLDER)
    page = markdown_to_html(tmp_path / "report.md")
    section = re.search(r'<section id="frequency-response">.*?</section>', page, flags=re.S).group(0)
    png = base64.b64decode(re.search(r'src="data:image/png;base64,([^"]+)"', section).group(1))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    # one row per curve, with its jumps (none on this short stable stretch)
    assert "<td>run-up</td><td>2</td><td>none</td>" in section and "<td>run-down</td>" in section
    assert "100 N m" in section and "gearbox hash" in section
