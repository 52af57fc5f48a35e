"""agc-zoo report: one self-contained HTML page whose images render in headless Chromium."""

import base64
import json
import os
import platform
import re
import shutil
import subprocess

import pytest
from agc_zoo.main import app
from typer.testing import CliRunner

from sb3_agc.zoo.report import BUDGET
from sb3_agc.zoo.results import cpu_name, machine

runner = CliRunner()
IMAGE = re.compile(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)">')
PROBE = (
    "<script>document.body.dataset.rendered = Array.from(document.images)"
    ".filter(i => i.complete && i.naturalWidth > 300 && i.naturalHeight > 100).length;</script>"
)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "report.html"
    args = ["report", "pid", "zero", "--num-segs", "3", "--samples", "2", "--out", str(out)]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return out


def test_report_is_self_contained(report):
    page = report.read_text()
    images = IMAGE.findall(page)
    assert len(images) == 1 + 2  # the histograms, then one trajectory figure per sample segment
    for data in images:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    assert page.count("<img") == len(images)
    assert not re.search(r"(href|src)=\"(?!data:)", page) and "@import" not in page and "url(" not in page
    rows = re.findall(r"<tr><td>(\w+)</td><td>3</td>", page)
    assert rows == ["pid", "zero"]
    # each row's budget beside its costs: a controller does not train, and its evaluation ran here
    assert "<th>total_cost</th>" + "".join(f"<th>{c}</th>" for c in BUDGET) + "</tr>" in page
    budget = r"<td>1.200</td><td>[\d.]+</td><td>" + re.escape(machine()) + "</td></tr>"
    assert len(re.findall(r"<td></td><td></td><td></td><td></td>" + budget, page)) == 2


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium package")
def test_report_images_render_in_chromium(report, tmp_path):
    probed = tmp_path / "probed.html"
    probed.write_text(report.read_text().replace("</body>", PROBE + "</body>"))
    command = ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", probed.as_uri()]
    dom = subprocess.run(command, capture_output=True, text=True, timeout=300).stdout
    assert 'data-rendered="3"' in dom


def test_report_reuses_an_eval_json_and_refuses_one_on_other_segments(tmp_path):
    saved = tmp_path / "pid.json"
    result = runner.invoke(app, ["eval", "pid", "--num-segs", "3", "--json", str(saved)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    out = tmp_path / "report.html"
    args = ["report", str(saved), "zero", "--num-segs", "3", "--samples", "1", "--out", str(out)]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert re.findall(r"<tr><td>(\w+)</td><td>3</td><td>([\d.]+) ±", page)[0] == (
        "pid",
        f"{sum(r['lataccel_cost'] for r in json.loads(saved.read_text())['segments']) / 3:.3f}",
    )
    assert len(IMAGE.findall(page)) == 1 + 1  # the histograms, and the live entry's trajectory on one segment
    result = runner.invoke(app, ["report", str(saved), "--num-segs", "4", "--out", str(tmp_path / "r.html")])
    assert result.exit_code != 0 and "has no results for 1 of the segments" in str(result.exception)


@pytest.mark.parametrize(
    "cpuinfo, name",
    [
        # the first processor's block names the CPU; the widest vector instructions follow it
        (
            "processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: sse2 avx2 avx512f\n\nprocessor\t: 1\nmodel name\t: other\n",
            "AMD EPYC (AVX-512)",
        ),
        ("model name : Intel(R) Xeon(R) CPU\nflags : sse2 avx avx2\n", "Intel(R) Xeon(R) CPU (AVX2)"),
        ("model name : Old CPU\nflags : sse2\n", "Old CPU"),
        ("processor : 0\nFeatures : fp asimd\n", ""),  # an ARM cpuinfo names no model: the architecture says enough
    ],
)
def test_cpu_name_reads_the_model_and_its_vector_width(tmp_path, cpuinfo, name):
    path = tmp_path / "cpuinfo"
    path.write_text(cpuinfo)
    assert cpu_name(path) == name


def test_machine_names_the_cpu_and_counts_what_this_process_may_use(tmp_path):
    assert cpu_name(tmp_path / "missing") == platform.processor()
    cpus = len(os.sched_getaffinity(0))
    assert machine().startswith(f"{platform.machine()} {cpu_name()}".strip() + f", {cpus} CPU")
