"""``robconf report``: the HTML over logs, opened in a real browser (headless Chromium via Playwright).

The browser is found by ``make browser`` (tests/browser.py: ``ROBCONF_CHROMIUM``, the
system's chromium, a snap, Playwright's own), a set-up step that ``make test`` runs first; a
test never installs anything. Without a browser the browser tests skip with one line naming
that step, and the rest of the file runs.
"""

from __future__ import annotations

import base64
import re
import shutil
import time
from pathlib import Path

import pytest
from conftest import REPO, make_simple_log

import robconf
from robconf.exceptions import DataError, UsageError
from robconf.report import build_report, write_report

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]
CASE_STUDIES = [f"{s}-{o}" for s in ("anbot-blasting", "smart-hoist", "teleop", "role-change")
                for o in ("normal", "poor")]


@pytest.fixture(scope="module")
def browser():
    from browser import SKIP_REASON, find_chromium
    from playwright.sync_api import sync_playwright

    path = find_chromium()
    if path is None:
        pytest.skip(SKIP_REASON)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(path), args=FLAGS)
        yield b
        b.close()


def open_report(browser, path: Path):
    """Load the report at 1366x768 with every non-file/data request refused; what happened."""
    page = browser.new_page(viewport={"width": 1366, "height": 768})
    errors: list[str] = []
    foreign: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def route(r):
        url = r.request.url
        if url.startswith(("data:", "file:")):
            r.continue_()
        else:
            foreign.append(url)
            r.abort()

    page.route("**/*", route)
    t0 = time.perf_counter()
    page.goto(path.as_uri(), wait_until="load")
    seconds = time.perf_counter() - t0
    return page, errors, foreign, seconds


@pytest.fixture(scope="module")
def case_study_logs(tmp_path_factory) -> list[Path]:
    """The 8 demo case studies scored and with role changes (what the demo's roles step writes)."""
    out = tmp_path_factory.mktemp("cases")
    paths = []
    for name in CASE_STUDIES:
        with robconf.read_log(REPO / "sample_logs" / f"{name}.h5") as log:
            conf = robconf.score(log)
            paths.append(log.with_results(conf, robconf.roles(conf)).save(out / f"{name}-roles.h5"))
    return paths


@pytest.mark.slow
def test_report_of_the_case_studies_in_a_browser(browser, case_study_logs, tmp_path):
    out = tmp_path / "report.html"
    report = write_report([*case_study_logs, REPO / "sample_logs" / "grasp-reaction.h5"], out, title="Case studies")
    assert out.stat().st_size < 10e6
    text = out.read_text()
    # self-contained: no URL to fetch anything from, no script
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", text)
    assert "<script" not in text and "http://" not in text and "https://" not in text
    page, errors, foreign, seconds = open_report(browser, out)
    try:
        assert errors == [] and foreign == []
        assert seconds < 3.0, f"the report took {seconds:.2f} s to load"
        widths = page.evaluate("Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)")
        # per roles log: confidence and role change; per task: spec shapes; blasting and path logs: the path
        assert len(widths) >= 8 * 2 + 4 + 4 and min(widths) > 0
        targets = page.evaluate("Array.from(document.querySelectorAll('nav a')).map(a => a.getAttribute('href'))")
        assert len(targets) >= 2 + 9 + 8 * 2
        missing = page.evaluate("hrefs => hrefs.filter(h => !document.getElementById(h.slice(1)))", targets)
        assert missing == []
        # keyboard: Tab reaches the first entry of the contents, Enter goes there
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.getAttribute('href')") == "#findings"
        page.keyboard.press("Enter")
        assert page.evaluate("location.hash") == "#findings"
        page.evaluate("window.scrollTo(0, 0)")
        # findings first, one paragraph per log, all within the first three screens
        bottoms = page.evaluate("Array.from(document.querySelectorAll('#findings .finding'))"
                                ".map(p => p.getBoundingClientRect().bottom + window.scrollY)")
        assert len(bottoms) == len(report.logs) == 9 and max(bottoms) <= 3 * 768
        # then one summary table per kind of result: confidence, role changes (the raw grasp log has none)
        tables = page.evaluate("Array.from(document.querySelectorAll('#summary table'))"
                               ".map(t => t.querySelectorAll('tbody tr').length)")
        assert tables == [8, 8]
        # short enough to read with the details collapsed; the appendix is collapsed
        assert page.evaluate("document.documentElement.scrollHeight") <= 15_000
        assert page.evaluate("Array.from(document.querySelectorAll('details')).every(d => !d.open)")
        shot = tmp_path / "report-1366x768.png"
        page.screenshot(path=str(shot))
        assert shot.stat().st_size > 10_000
        # printed: the contents do not stay beside the text
        page.emulate_media(media="print")
        assert page.evaluate("getComputedStyle(document.querySelector('nav')).position") == "static"
    finally:
        page.close()


def test_report_content_of_one_log(case_study_logs, tmp_path):
    report = build_report([case_study_logs[1]])
    html = report.html
    for heading in ("Metadata", "Streams", "/confidence", "/roles", "Provenance", "Role changes",
                    "Components and attribution"):
        assert heading in html
    # provenance: the command and the input hashes are shown
    assert "sha256" in html or "hash" in html
    assert "robconf report: anbot-blasting-poor-roles.h5" in html
    # every figure decodes as a PNG
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(images) == 5  # confidence, spec shapes, role change, path, ω curves
    assert all(base64.b64decode(i).startswith(b"\x89PNG") for i in images)


def test_a_log_without_result_groups_is_reported_as_it_is(tmp_path, cli):
    raw = make_simple_log(tmp_path / "raw.h5")
    out = tmp_path / "r.html"
    result = cli("report", raw, "-o", out)
    assert result.exit_code == 0, result.output
    html = out.read_text()
    assert "no result groups yet" in html and "Streams" in html and "robot" in html
    assert "note: " in result.output and "no result groups" in result.output


def test_a_non_log_among_the_inputs_is_noted(tmp_path, cli):
    raw = make_simple_log(tmp_path / "raw.h5")
    other = tmp_path / "notes.txt"
    other.write_text("not a log")
    out = tmp_path / "r.html"
    result = cli("report", raw, other, "-o", out, "--json")
    assert result.exit_code == 0
    html = out.read_text()
    assert "Inputs not read" in html and "notes.txt" in html
    assert "warning: skipped" in result.stderr


def test_only_non_logs_is_a_data_error_and_writes_nothing(tmp_path, cli):
    other = tmp_path / "notes.txt"
    other.write_text("not a log")
    out = tmp_path / "r.html"
    result = cli("report", other, "-o", out)
    assert result.exit_code == 3 and result.stderr.startswith("error: no input is a readable robconf log")
    assert not out.exists()
    with pytest.raises(DataError):
        build_report([other])


@pytest.mark.parametrize("where", ["missing-folder", "folder", "stdout", "input"])
def test_unwritable_output_is_a_usage_error_before_reading(tmp_path, cli, where):
    raw = make_simple_log(tmp_path / "raw.h5")
    before = raw.read_bytes()
    dest = {"missing-folder": tmp_path / "nope" / "r.html", "folder": tmp_path, "stdout": "-", "input": raw}[where]
    result = cli("report", raw, "-o", dest)
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ")
    assert raw.read_bytes() == before
    assert not (tmp_path / "nope").exists()


def test_write_failure_is_a_clear_error(tmp_path, monkeypatch):
    raw = make_simple_log(tmp_path / "raw.h5")

    def refuse(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("robconf.scoring.spec_fit.write_text_atomic", refuse)
    with pytest.raises(UsageError, match="cannot write the report: Permission denied"):
        write_report([raw], tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()


def test_no_inputs_is_a_usage_error():
    with pytest.raises(UsageError, match="no logs"):
        build_report([])


def test_batch_report(tmp_path, cli):
    logs = tmp_path / "logs"
    logs.mkdir()
    for name in ("teleop-normal", "teleop-poor"):
        shutil.copy(REPO / "sample_logs" / f"{name}.h5", logs)
    (tmp_path / "p.yaml").write_text("steps:\n  - score\n  - roles\n")
    out = tmp_path / "out"
    out.mkdir()
    result = cli("batch", tmp_path / "p.yaml", logs, "-o", out, "--report", "--quiet")
    assert result.exit_code == 0, result.output
    html = (out / "report.html").read_text()
    assert "Summary tables" in html and "teleop-normal.h5" in html and "teleop-poor.h5" in html
    assert html.count('<section id="log-') == 2


def test_make_browser_finds_a_given_chromium_or_says_what_to_install(tmp_path, monkeypatch, capsys):
    """The set-up step: ROBCONF_CHROMIUM first; with no browser anywhere it prints the choices
    (and installs nothing without --install), and the tests skip naming it."""
    import browser as setup

    fake = tmp_path / "chrome"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    monkeypatch.setenv("ROBCONF_CHROMIUM", str(fake))
    assert setup.find_chromium() == fake
    monkeypatch.setenv("ROBCONF_CHROMIUM", str(tmp_path / "missing"))
    assert setup.find_chromium() is None and setup.main([]) == 2  # a wrong path is said, not replaced
    monkeypatch.delenv("ROBCONF_CHROMIUM")
    monkeypatch.setattr(setup, "SYSTEM", [])
    monkeypatch.setattr(setup, "ON_PATH", [])
    monkeypatch.setenv("PLAYWRIGHT_BROWSERS_PATH", str(tmp_path))
    monkeypatch.setattr(setup.Path, "home", lambda: tmp_path)
    capsys.readouterr()
    assert setup.find_chromium() is None and setup.main([]) == 0
    out = capsys.readouterr().out
    assert "apt-get install chromium" in out and "playwright install chromium" in out and "ROBCONF_CHROMIUM" in out
    assert "make browser" in setup.SKIP_REASON
