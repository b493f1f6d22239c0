"""``spline-stack figures``: the figure registry, the drawers' signal look-up by name, the HTML
index, and the generated page opened in headless Chromium (every image loaded).

The browser test runs the command on a subset (``SUBSET``: one figure of every source kind, a
closed-loop slosh run, the two aircraft runs of the Fig 6.9 overlay, and a figure that is not
reproduced); ``SPLINE_FIGURES_FULL=1`` runs the whole registry instead. It is skipped when
Chromium is missing, unless ``SPLINE_REQUIRE_BROWSER`` is set (CI), in which case it fails.
"""
from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spline_msgs_py.signals import Signals
from spline_stack.closed_loop import SimResult
from spline_stack.figure_plots import DRAWERS, named_column, reference_model_state
from spline_stack.figures import (
    MODEL_PREFIX, NAME_RE, REGISTRY, Note, SeedFigure, format_metric, render_index, select,
)
from spline_stack.scenario import list_scenarios, load_scenario
from spline_stack.zero_dynamics_plots import PORTRAITS

ROOT = Path(__file__).resolve().parents[1]
SEED_TEXT = Path(os.environ.get("SPLINE_SEED_TEXT", "/work/shared/seed/000_3fb9f90ddf28f494.txt"))
SUBSET = ("fig_2_1", "fig_2_2", "fig_2_5", "fig_3_4", "fig_5_3", "fig_6_9")
MODEL_FIGURES = {"basis", "jet", *PORTRAITS}


# -- the registry ------------------------------------------------------------------------------
def test_registry_names_are_unique_and_match_their_numbers():
    names = [f.name for f in REGISTRY]
    assert len(names) == len(set(names))
    for f in REGISTRY:
        m = NAME_RE.match(f.name)
        assert m, f.name
        assert f"{m.group(1)}.{m.group(2)}" == f.number
    # registry order is the seed's order
    keys = [tuple(int(p) for p in f.number.split(".")) for f in REGISTRY]
    assert keys == sorted(keys)


def test_every_entry_has_a_caption_and_either_a_drawer_or_a_reason():
    for f in REGISTRY:
        assert f.caption.strip(), f.name
        if f.reproduced:
            assert f.draw in DRAWERS, f.name
            assert f.plotted.strip() and f.metrics, f.name
            assert f.sources, f"{f.name}: no scenario or model"
        else:
            assert f.reason.strip(), f"{f.name}: not reproduced without a reason"
            assert not f.scenarios


def test_every_scenario_of_the_registry_exists_and_loads():
    shipped = set(list_scenarios())
    for f in REGISTRY:
        for name in f.scenarios:
            assert name in shipped, f"{f.name}: unknown scenario {name}"
            assert load_scenario(name).name == name
        if f.model:
            assert not f.scenarios and f.model in MODEL_FIGURES, f.name
            assert f.sources == (MODEL_PREFIX + f.model,)


def test_every_figure_a_scenario_claims_is_reproduced():
    # scenario files list the figures they belong to ("Fig 6.9"); each must be drawn here
    reproduced = {f.number for f in REGISTRY if f.reproduced}
    for name in list_scenarios():
        for label in load_scenario(name).figures:
            assert label.startswith("Fig "), (name, label)
            assert label[4:] in reproduced, f"{name} claims {label}, which the registry does not draw"


def test_overlay_of_fig_6_9_compares_with_and_without_v_eta():
    f = select(["fig_6_9"])[0]
    assert f.draw == "overlay" and len(f.scenarios) == 2 and len(f.labels) == 2
    with_, without = (load_scenario(s).doc.section("controller")["params"] for s in f.scenarios)
    assert with_.get("v_eta", True) is True and without["v_eta"] is False


def _seed_captions() -> dict[str, str]:
    text = SEED_TEXT.read_text(encoding="utf-8")
    return {m.group(1): m.group(2).strip() for m in re.finditer(r"^Figure (\d+\.\d+): (.+)$", text, re.M)}


@pytest.mark.skipif(not SEED_TEXT.is_file(), reason="seed text not available (SPLINE_SEED_TEXT)")
def test_captions_are_the_seeds_and_every_seed_figure_is_listed():
    seed = _seed_captions()
    listed = {f.number: f for f in REGISTRY}
    assert set(seed) <= set(listed), f"seed figures missing from the registry: {set(seed) - set(listed)}"
    for number, f in listed.items():
        if number in seed:
            assert f.caption == seed[number], number
        else:  # listed without a caption: the seed text has none, and the entry says so
            assert f.caption.startswith("(no caption in the seed text") and not f.reproduced


def test_notes_name_an_existing_doc_that_says_so():
    notes = [n for f in REGISTRY for n in f.notes]
    assert notes
    for n in notes:
        doc = ROOT / n.doc
        assert doc.is_file(), n.doc
        assert n.phrase in doc.read_text(encoding="utf-8"), f"{n.doc} no longer contains {n.phrase!r}"


def test_docs_table_lists_every_figure():
    text = (ROOT / "docs" / "figures.md").read_text(encoding="utf-8")
    for f in REGISTRY:
        row = next((line for line in text.splitlines() if line.startswith(f"| {f.number} |")), None)
        assert row is not None, f"docs/figures.md has no row for {f.number}"
        assert ("not reproduced" in row) != f.reproduced, row


def test_select_keeps_registry_order_and_rejects_unknown_names():
    assert [f.name for f in select(["fig_6_9", "fig_2_2"])] == ["fig_2_2", "fig_6_9"]
    assert select(None) == REGISTRY
    with pytest.raises(ValueError, match="--only: unknown figure 'fig_9_9'"):
        select(["fig_2_2", "fig_9_9"])
    with pytest.raises(ValueError, match="--only"):
        select([""])


# -- metrics and the page ------------------------------------------------------------------------
def test_format_metric_labels_lists_with_signal_names_and_tolerates_missing_keys():
    m = {"outputs": ["v_z", "theta"], "inputs": ["F_T"], "rms_e": [0.5, 0.00012345], "max_abs_u": [3.0],
         "aircraft": {"state_names": ["alpha", "q"], "rms_state_error_per_state": [1.0, 2.0],
                      "rms_state_error_settled": None}}
    assert format_metric(m, "rms_e") == "v_z: 0.5, theta: 0.0001234"
    assert format_metric(m, "max_abs_u") == "F_T: 3"
    assert format_metric(m, "aircraft.rms_state_error_per_state") == "alpha: 1, q: 2"
    assert format_metric(m, "aircraft.rms_state_error_settled") == "null"
    assert format_metric(m, "rms_e_settled") is None
    assert format_metric(m, "slosh.anything") is None
    # a list whose length does not match the names is shown unlabelled
    assert format_metric({"outputs": ["y"], "rms_e": [1.0, 2.0]}, "rms_e") == "[1, 2]"


def test_index_escapes_text_and_links_only_drawn_images():
    evil = SeedFigure("9.1", 'a <blink>"caption"</blink> & <script>x</script>', draw="error", scenarios=("s<1>",),
                      plotted="y < 1", metrics=("rms_e",), notes=(Note("n <marquee>", "docs/x.md", "p"),))
    failed = SeedFigure("9.2", "drawn but failed", draw="error", scenarios=("s2",), plotted="p", metrics=("rms_e",))
    not_drawn = SeedFigure("9.3", "sketch & co", reason="a <drawing>")
    page = render_index([evil, failed, not_drawn], {"s<1>": {"outputs": ["y"], "rms_e": [0.25]}},
                        {evil.name: evil.png, failed.name: None, not_drawn.name: None},
                        {failed.name: "ValueError: boom <x>"})
    for tag in ("<script", "<blink", "<marquee", "<drawing", "<x>", "s<1>"):
        assert tag not in page, tag
    assert html.escape('a <blink>"caption"</blink> & <script>x</script>') in page
    assert re.findall(r'<img src="([^"]+)"', page) == ["fig_9_1.png"]
    assert "y: 0.25" in page
    assert "Not drawn: ValueError: boom &lt;x&gt;" in page
    assert "not reproduced: a &lt;drawing&gt;" in page
    assert not re.search(r'(src|href)="(https?:)?//', page)  # no external resources


def test_a_figure_that_fails_to_draw_is_reported_and_leaves_no_stale_image(tmp_path, monkeypatch):
    from spline_stack import figure_plots
    from spline_stack.figures import make_figures

    def broken(spec, runs, path):
        raise ValueError("no signal y")

    monkeypatch.setitem(figure_plots.DRAWERS, "fit", broken)
    (tmp_path / "fig_2_2.png").write_bytes(b"old")
    summary = make_figures(tmp_path, only=["fig_2_2", "fig_2_3"], jobs=1)
    assert summary["figures"] == {"fig_2_2": None, "fig_2_3": None}
    assert summary["failed"]["fig_2_2"].startswith("ValueError: no signal y")
    assert not (tmp_path / "fig_2_2.png").exists()
    page = (tmp_path / "index.html").read_text()
    assert "<img" not in page and "Not drawn: ValueError: no signal y" in page
    # the fit itself ran: its metrics are in figures.json
    doc = json.loads((tmp_path / "figures.json").read_text())
    assert doc["metrics"]["spline_fit_cos2x"]["n_coefficients"] == 8


# -- drawers read signals by name ----------------------------------------------------------------
def _aircraft_like_result(order: tuple[str, ...], outputs_are_states: bool) -> SimResult:
    """A synthetic aircraft-like run: states in ``order``; ``x_m`` either logged as extras
    (today) or as the reference of outputs that are all the states."""
    t = np.linspace(0.0, 10.0, 101)
    x = np.column_stack([np.sin(t + i) for i, _ in enumerate(order)])
    xm = 0.5 * x
    states = Signals(order, ("rad",) * len(order))
    if outputs_are_states:
        y, yd, outputs, extras = x, xm, states, {}
    else:
        i = order.index("alpha")
        y, yd, outputs = x[:, [i]], np.zeros((len(t), 1)), Signals(("alpha",), ("rad",))
        extras = {f"x_m_{n}": xm[:, k] for k, n in enumerate(order)}
    u = np.zeros((len(t), 1))
    return SimResult(t=t, x=x, u=u, y=y, yd=yd, e=y - yd, states=states, inputs=Signals(("v_delta_e",), ("V^2",)),
                     outputs=outputs, extras=extras)


@pytest.mark.parametrize("outputs_are_states", [False, True])
def test_reference_model_state_is_found_by_name_in_both_output_sets(outputs_are_states):
    order = ("q", "beta", "alpha", "p", "r")
    res = _aircraft_like_result(order, outputs_are_states)
    alpha = named_column(res, "states", "alpha")
    np.testing.assert_allclose(alpha, np.sin(res.t + 2))
    np.testing.assert_allclose(reference_model_state(res, "alpha"), 0.5 * alpha)
    assert named_column(res, "states", "nope") is None and reference_model_state(res, "nope") is None


@pytest.mark.parametrize("outputs_are_states", [False, True])
def test_state_error_and_overlay_drawers_accept_reordered_states(tmp_path, outputs_are_states):
    from types import SimpleNamespace

    runs = {n: SimpleNamespace(result=_aircraft_like_result(("r", "alpha", "q", "beta", "p"), outputs_are_states))
            for n in ("a", "b")}
    spec = SeedFigure("6.9", "c", draw="overlay", scenarios=("a", "b"), signals=("alpha",), labels=("1", "2"),
                      plotted="p", metrics=("rms_e",))
    DRAWERS["overlay"](spec, runs, tmp_path / "o.png")
    spec = SeedFigure("6.2", "c", draw="state_errors", scenarios=("a",), signals=("alpha", "q", "beta", "p", "r"),
                      plotted="p", metrics=("rms_e",))
    DRAWERS["state_errors"](spec, runs, tmp_path / "e.png")
    assert (tmp_path / "o.png").stat().st_size > 0 and (tmp_path / "e.png").stat().st_size > 0
    # a figure whose signals the run does not have fails, naming them
    spec = SeedFigure("5.7", "c", draw="error", scenarios=("a",), signals=("v_z",), plotted="p", metrics=("rms_e",))
    with pytest.raises(ValueError, match="v_z"):
        DRAWERS["error"](spec, runs, tmp_path / "x.png")


# -- the command and the page in headless Chromium ----------------------------------------------
def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


_CHECK_SCRIPT = """<script>
window.addEventListener("load", function () {
  var r = {total: 0, loaded: [], failed: []}, im = document.images;
  r.total = im.length;
  for (var i = 0; i < im.length; i++) {
    var src = im[i].getAttribute("src");
    if (im[i].complete && im[i].naturalWidth > 0) { r.loaded.push(src); } else { r.failed.push(src); }
  }
  var p = document.createElement("pre"); p.id = "image-check"; p.textContent = JSON.stringify(r);
  document.body.appendChild(p);
});
</script>"""


def _load_in_chromium(browser: str, page: Path, extra_html: str = "") -> dict:
    """Open a copy of ``page`` (same folder, so relative images resolve) with a script that writes
    which images loaded into the DOM; dump the DOM and parse that."""
    copy = page.with_name("_image_check.html")
    copy.write_text(page.read_text(encoding="utf-8").replace("</body>", extra_html + _CHECK_SCRIPT + "</body>"),
                    encoding="utf-8")
    profile = page.parent / "_chromium_profile"
    proc = subprocess.run(
        [browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
         f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", copy.as_uri()],
        capture_output=True, text=True, timeout=120)
    copy.unlink()
    shutil.rmtree(profile, ignore_errors=True)
    m = re.search(r'<pre id="image-check">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"no load result in the dumped DOM (rc {proc.returncode}): {proc.stderr[-2000:]}"
    return json.loads(html.unescape(m.group(1)))


@pytest.fixture(scope="module")
def browser() -> str:
    path = _chromium()
    if path is None:
        if os.environ.get("SPLINE_REQUIRE_BROWSER"):
            pytest.fail("SPLINE_REQUIRE_BROWSER is set but no chromium is installed (apt-get install chromium)")
        pytest.skip("chromium not installed (set SPLINE_REQUIRE_BROWSER=1 to make this a failure)")
    return path


@pytest.fixture(scope="module")
def figures_dir(tmp_path_factory) -> tuple[Path, tuple[SeedFigure, ...], dict]:
    out = tmp_path_factory.mktemp("figures")
    only = None if os.environ.get("SPLINE_FIGURES_FULL") else SUBSET
    cmd = [sys.executable, "-m", "spline_stack.cli", "figures", "--out", str(out), "--jobs", "2", "--quiet"]
    if only:
        cmd += ["--only", ",".join(only)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-4000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    return out, select(only), summary


def test_figures_command_writes_every_selected_figure(figures_dir):
    out, figs, summary = figures_dir
    assert summary["failed"] == {}
    for f in figs:
        png = out / f.png
        assert png.is_file() == f.reproduced, f.name
        if f.reproduced:
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "figures.json").read_text())
    assert [e["name"] for e in doc["registry"]] == [f.name for f in figs]
    for f in figs:
        for key in f.scenarios:
            assert key in doc["metrics"] and doc["metrics"][key].get("scenario") == key


def test_index_images_all_load_in_headless_chromium(figures_dir, browser):
    out, figs, _ = figures_dir
    page = out / "index.html"
    text = page.read_text(encoding="utf-8")
    assert "<script" not in text and not re.search(r'(src|href)="(https?:)?//', text)
    result = _load_in_chromium(browser, page)
    reproduced = [f.png for f in figs if f.reproduced]
    assert result["failed"] == []
    assert result["total"] == len(reproduced)
    assert sorted(result["loaded"]) == sorted(reproduced)
    for f in figs:
        assert f"Figure {f.number}" in text
        if not f.reproduced:
            assert "not reproduced: " + html.escape(f.reason) in text


def test_image_check_detects_a_missing_image(figures_dir, browser):
    # the check itself can fail: an image that does not exist is reported as not loaded
    out, figs, _ = figures_dir
    result = _load_in_chromium(browser, out / "index.html", '<img src="no_such_figure.png" alt="x">')
    assert result["failed"] == ["no_such_figure.png"]
    assert result["total"] == sum(f.reproduced for f in figs) + 1
