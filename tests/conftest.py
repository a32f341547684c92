"""Shared fixtures: the read-only data folder ``../shared`` beside the repository."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# a script run in a child process by test_opensees.py, not a test module (importing it needs openseespy)
collect_ignore = ["opensees_frame.py"]

SHARED = Path(os.environ.get("STST_SHARED", Path(__file__).resolve().parents[1].parent / "shared"))
MOTIONS = SHARED / "data" / "motions"


@pytest.fixture(scope="session")
def motions_dir() -> Path:
    """The recorded ground motions; the test is skipped when ``../shared`` is absent."""
    if not MOTIONS.is_dir():
        pytest.skip(f"recorded motions not found at {MOTIONS} (set STST_SHARED to the shared/ folder)")
    return MOTIONS


@pytest.fixture
def chromium():
    """A headless Chromium under Selenium (Debian's ``chromium`` and ``chromium-driver``), quit afterwards."""
    import shutil

    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (the test extra)")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    binary, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if binary is None or driver_path is None:
        pytest.skip("Debian's chromium and chromium-driver are not installed (.ci/run installs them)")
    options = Options()
    options.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1000,1300"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        yield driver
    finally:
        driver.quit()


FIND_ABORT_BUTTON = """
const find = (root) => {
  const hit = root.querySelector('button.bk-btn-danger');
  if (hit) return hit;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const h = find(el.shadowRoot); if (h) return h; }
  return null;
};
return find(document);
"""  # Bokeh draws its widgets inside shadow roots


@pytest.fixture
def abort_button():
    """The monitor page's abort button in a Selenium driver's page, or None: ``abort_button(driver)``."""
    return lambda driver: driver.execute_script(FIND_ABORT_BUTTON)


@pytest.fixture
def page_at_normal_priority(monkeypatch):
    """Monitor page processes (stst.monitor.process) started by the test, or by a command it runs, keep
    the normal priority: on a loaded machine an idle-class page gets no CPU time and never starts."""
    from stst.monitor.process import PRIORITY_ENV

    monkeypatch.setenv(PRIORITY_ENV, "normal")
