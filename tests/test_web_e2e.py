"""Issue 14, end to end in a real browser: Debian's chromium driven by Playwright.

The session's ``railvib serve`` (embedded default) and one browser for the module. The page picks a
shared scenario, submits it, follows the job to ``succeeded``, draws the receptances
(magnitude and phase: two traces per receptance series the API has), and a CSV
downloaded through the page equals the API's CSV of that series; a bad value puts the
API's message beside its field. Skipped, with the reason, where chromium or Playwright is
missing (``.ci/run`` installs chromium).
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import httpx
import pytest

from tests.service import wait_for
from tests.test_web_batch import broadband

# one browser and one service for the module: its tests run in one xdist worker
pytestmark = [pytest.mark.xdist_group("web_e2e"), pytest.mark.service, pytest.mark.slow]

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
EXAMPLE = "metro_slab_steel_wheel"
RECEPTANCES = ("wheel.receptance", "track.receptance", "slab.receptance")
OPEN = ("queued", "running")

# the browser first: without it the module is skipped before Playwright is imported
# (~0.4 s of CPU in every pytest process that collects it); Playwright itself by the
# fixture below, when the module first runs (in the one xdist worker that runs it)
if not Path(CHROMIUM).is_file() and shutil.which("chromium") is None:
    pytest.skip(f"no browser: {CHROMIUM} is not installed", allow_module_level=True)


@pytest.fixture(scope="session", autouse=True)
def sync_api():
    """Playwright, imported when the module's first test runs (autouse, and of the
    session's scope as the service is: set up before it, so that without Playwright
    every test is skipped at once)."""
    return pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")


@pytest.fixture(scope="module")
def service(embedded_service):
    """The session's embedded service (its other users submit and read their own jobs;
    the page lists and reads only the jobs it submitted)."""
    return embedded_service


@pytest.fixture(scope="module")
def page(sync_api, service):
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        context = browser.new_context(
            accept_downloads=True, viewport={"width": 1500, "height": 950}
        )
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(service.url + "/")
        page.wait_for_selector(f'#example option[value="{EXAMPLE}"]', state="attached")
        yield page
        context.close()
        browser.close()
    assert not errors, errors


def test_submit_a_shared_scenario_watch_it_and_see_its_plots(service, page):
    page.select_option("#example", EXAMPLE)
    page.wait_for_selector('#scenario-form input[data-path="vehicle.wheelset_mass"]')
    page.click("#submit")
    item = page.wait_for_selector("#job-list li.job.selected")
    job_id = item.get_attribute("data-id")
    assert item.get_attribute("data-status") in ("queued", "running", "succeeded")
    page.wait_for_selector(
        f'#job-list li[data-id="{job_id}"][data-status="succeeded"]', timeout=240_000
    )
    with service.client() as c:
        job = wait_for(c, job_id)
        assert job["status"] == "succeeded", job.get("error")
        names = c.get(f"/v1/jobs/{job_id}/series").json()["names"]
        api_csv = c.get(f"/v1/jobs/{job_id}/series/track.receptance", params={"format": "csv"})
    expected = 2 * sum(n in names for n in RECEPTANCES)  # magnitude and phase of each
    assert expected == 6
    page.wait_for_function(
        "n => document.querySelectorAll('#plot-receptances .scatterlayer .trace').length === n",
        arg=expected,
    )
    box = page.locator("#plot-receptances svg.main-svg").first.bounding_box()
    assert box["width"] > 300 and box["height"] > 300
    legend = page.locator("#plot-receptances .legendtext").all_text_contents()
    assert legend == [n for n in RECEPTANCES if n in names]
    assert page.locator("#summary-cards .card").count() >= 1

    page.click('#result-tabs .tab[data-tab="contact"]')
    page.wait_for_function(
        "() => document.querySelectorAll('#plot-contact-bands .barlayer .trace').length === 1"
    )
    page.fill("#criterion-contact", "75")
    page.wait_for_selector("#margin-contact .pass, #margin-contact .fail")

    page.click('#result-tabs .tab[data-tab="downloads"]')
    link = page.locator('#downloads-table tr[data-series="track.receptance"] a', has_text="CSV")
    with page.expect_download() as info:
        link.click()
    download = info.value
    assert download.suggested_filename == "track.receptance.csv"
    assert Path(download.path()).read_text() == api_csv.text
    rows = len(page.locator("#downloads-table tbody tr").all())
    assert rows == len(names)


def _load_example(page) -> None:
    """Load EXAMPLE into the form and wait until it is there (the page is shared by the
    module's tests: the example may already be selected, and loading is asynchronous, so
    a field filled before the load ends would be overwritten)."""
    page.wait_for_selector(f'#example option[value="{EXAMPLE}"]', state="attached")
    page.evaluate("window.railvib.doc = null")
    if page.input_value("#example") == EXAMPLE:
        page.dispatch_event("#example", "change")
    else:
        page.select_option("#example", EXAMPLE)
    page.wait_for_function("() => window.railvib.doc !== null")
    page.wait_for_selector('#scenario-form input[data-path="vehicle.wheelset_mass"]')


def test_a_bad_value_shows_the_apis_message_beside_its_field(page):
    _load_example(page)
    mass = page.locator('#scenario-form input[data-path="vehicle.wheelset_mass"]')
    mass.fill("-700 kg")
    mass.dispatch_event("change")
    page.click("#validate")
    error = page.locator('#scenario-form .field[data-path="vehicle.wheelset_mass"] > .field-error')
    error.wait_for(state="visible")
    assert error.inner_text().strip()
    assert page.locator("#errors-summary").is_visible()
    assert "vehicle.wheelset_mass" in page.locator("#errors-summary").inner_text()
    # the same document through the API names the same field with the same message
    doc = json.loads(page.evaluate("JSON.stringify(window.railvib.doc)"))
    r = httpx.post(page.url.split("?")[0].rstrip("/") + "/v1/validate", json=doc)
    assert r.status_code == 422
    messages = {e["field"]: e["message"] for e in r.json()["errors"]}
    assert messages["vehicle.wheelset_mass"] in error.inner_text()

    page.click('.scenario .tab[data-view="json"]')
    page.fill("#scenario-json", '{"schema_version": 1, "speed": ')
    page.click("#validate")
    page.wait_for_selector("#errors-summary:has-text('not valid JSON')")


def test_log_lines_are_json_with_the_job_id(service, page):
    """Every log line of the service that names a job (the API's access lines, the
    worker's task lines) carries that job's id in ``job_id``."""
    lines = [json.loads(x) for x in service.read_log().splitlines() if x.startswith("{")]
    jobs = {j["id"] for j in httpx.get(service.url + "/v1/jobs").json()["items"]}
    assert jobs
    about_a_job = 0
    for line in lines:
        text = json.dumps({k: v for k, v in line.items() if k != "job_id"})
        named = [j for j in jobs if j in text]
        if named:
            about_a_job += 1
            assert line["job_id"] in named, line
    loggers = {line["logger"] for line in lines if line["job_id"] in jobs}
    assert {"uvicorn.access", "celery.app.trace", "celery.worker.strategy"} <= loggers
    assert about_a_job >= 5


def test_a_studys_table_links_its_members_and_its_bands_shade_their_bars(service, page):
    """Issue 16 on the page: a small study's table (one row per member, sortable, each
    linked to its job) and its 5-95 % band and median drawn over a member's third-octave
    bars. What the numbers are is tested at the API level (tests/test_web_batch.py)."""
    sample = {"track.pad.stiffness": {"distribution": "lognormal", "median": "300 MN/m",
                                      "sigma": 0.3}}  # fmt: skip
    body = {"name": "pad study", "base": broadband(), "sample": sample, "count": 3, "seed": 5}
    with service.client() as c:
        r = c.post("/v1/batches", json=body)
        assert r.status_code == 202, r.text
        batch_id = r.json()["id"]
        deadline = time.monotonic() + 240
        while (batch := c.get(f"/v1/batches/{batch_id}").json())["status"] in OPEN:
            assert time.monotonic() < deadline, batch
            time.sleep(0.2)
        assert batch["status"] == "succeeded", batch
    jobs = [j["id"] for j in batch["jobs"]]
    page.goto(f"{service.url}/?batch={batch_id}")
    page.wait_for_function(
        "n => document.querySelectorAll('#batch-table tbody tr[data-status=succeeded]')"
        ".length === n",
        arg=len(jobs),
    )
    heads = page.locator("#batch-table thead th").all_inner_texts()
    assert heads[:3] == ["member", "status", "track.pad.stiffness [N/m]"]
    assert "p2_frequency_Hz [Hz]" in heads
    links = page.locator("#batch-table tbody a.member-link")
    assert [links.nth(i).get_attribute("href") for i in range(len(jobs))] == [
        f"/?job={j}" for j in jobs
    ]
    # sorted by the sampled stiffness, highest first (the second click reverses)
    stiffness = {j["id"]: j["values"]["track.pad.stiffness"] for j in batch["jobs"]}
    page.click('#batch-table th[data-key="track.pad.stiffness"]')
    page.click('#batch-table th[data-key="track.pad.stiffness"]')
    page.wait_for_selector('#batch-table th[data-sort="desc"]')
    order = page.eval_on_selector_all("#batch-table tbody tr", "trs => trs.map(r => r.dataset.job)")
    assert order == sorted(jobs, key=lambda j: float(stiffness[j].split()[0]), reverse=True)

    page.click(f'#batch-table tr[data-job="{jobs[0]}"] a.member-link')
    page.wait_for_selector(f'#job-list li.job.selected[data-id="{jobs[0]}"]')
    page.wait_for_selector("#study-note:not([hidden])")
    page.click('#result-tabs .tab[data-tab="contact"]')
    page.wait_for_function(
        "() => document.querySelectorAll('#plot-contact-bands .barlayer .trace').length === 1"
        " && document.querySelectorAll('#plot-contact-bands .scatterlayer .trace').length === 3"
    )
    fill = page.locator("#plot-contact-bands .scatterlayer .js-fill").first.bounding_box()
    assert fill["width"] > 300 and fill["height"] > 20  # a shaded area, not an empty path
    legend = page.locator("#plot-contact-bands .legendtext").all_text_contents()
    assert "study 5–95 % (3 members)" in legend and "study median" in legend

    # a deep link draws its first plot from the receptance series alone, then the rest
    page.goto(f"{service.url}/?job={jobs[0]}")
    page.wait_for_selector("body[data-first-plot]")
    drawn = "() => performance.getEntriesByName('first-plot-from-series').length"
    assert page.evaluate(drawn) == 1
    with service.client() as c:
        names = c.get(f"/v1/jobs/{jobs[0]}/series").json()["names"]
    expected = 2 * sum(n in names for n in RECEPTANCES)
    assert page.locator("#plot-receptances .scatterlayer .trace").count() == expected
    page.wait_for_function(
        "n => document.querySelectorAll('#downloads-table tbody tr').length === n",
        arg=len(names),
    )  # the whole result followed
