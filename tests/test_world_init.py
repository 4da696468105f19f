"""`objsearch world edit`: the annotation page's server, and the page in a real headless browser."""

from __future__ import annotations

import json
import shutil
import threading
import urllib.error
import urllib.request

import pytest
import yaml
from click.testing import CliRunner

from objsearch.world import load_world
from objsearch.worldinit import editor_server, file_version
from objsearch_cli.world_init_cmd import init

from .conftest import write_ascii_map
from .test_segmentation import two_rooms


@pytest.fixture
def world(tmp_path):
    m = write_ascii_map(tmp_path, two_rooms(), resolution=0.1)
    out = tmp_path / "w"
    r = CliRunner().invoke(init, [str(m), "-o", str(out)])
    assert r.exit_code == 0, r.output
    return out / "world.yaml"


@pytest.fixture
def served(world):
    server, url = editor_server(world, 0)
    t = threading.Thread(target=server.serve_forever, daemon=True)
    t.start()
    yield world, url
    server.shutdown()
    server.server_close()


def get(url):
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.status, r.read()


def post(url, doc):
    req = urllib.request.Request(url, data=json.dumps(doc).encode(), headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        with exc:  # an unclosed error response leaks its socket
            return exc.code, json.loads(exc.read())


def test_serves_on_localhost_under_a_token(served):
    world, url = served
    assert url.startswith("http://127.0.0.1:")
    status, body = get(url)
    assert status == 200 and b"<svg id=\"map\">" in body
    assert get(url + "map.png")[1][:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(get(url + "data")[1])
    assert data["map"]["width"] == 43 and len(data["world"]["rooms"]) == 2 and "kitchen" in data["vocabulary"]
    # the room types the priors know, suggested first for a room's type: no furniture among them
    assert "kitchen" in data["room_types"] and "chair" not in data["room_types"]
    assert set(data["room_types"]) <= set(data["vocabulary"])
    root = url.split("/", 3)[:3]
    with pytest.raises(urllib.error.HTTPError) as exc:
        get("/".join(root) + "/wrong-token/data")
    assert exc.value.code == 404
    exc.value.close()


def test_save_validates_then_writes(served):
    world, url = served
    doc = json.loads(get(url + "data")[1])["world"]
    before = world.read_text()
    bad = json.loads(json.dumps(doc))
    bad["rooms"][0]["entrance"] = [99.0, 99.0]
    status, out = post(url + "save", {"world": bad})
    assert status == 422 and not out["saved"]
    assert any("rooms[0].entrance" in e and str(world) in e for e in out["errors"]), out
    assert world.read_text() == before  # refused: the file is untouched
    doc["rooms"][1]["type"] = "bedroom"
    doc["objects"] = [{"id": "table_1", "class": "table", "confidence": 1.0,
                       "box": {"x": 1.0, "y": 1.0, "yaw": 0.0, "length": 0.6, "width": 0.4}}]
    status, out = post(url + "save", {"world": doc})
    assert status == 200 and out == {"saved": True, "errors": [], "version": file_version(world)}
    w = load_world(world)
    assert [r.type for r in w.rooms] == ["unknown", "bedroom"] and w.objects[0].cls == "table"
    assert not list(world.parent.glob(".*check*"))  # no temp file left


def test_save_refuses_a_file_changed_since_the_page_loaded_it(served):
    """The page saves against the digest of the bytes it loaded: another writer in between gets a
    409 naming the file, the file is left as the other writer left it; saving against the digest
    the 409 returns (the page asks the user first) overwrites; a save's answer is the new digest."""
    import hashlib

    world, url = served
    data = json.loads(get(url + "data")[1])
    doc, loaded = data["world"], data["version"]
    assert loaded == hashlib.sha256(world.read_bytes()).hexdigest()[:16]
    elsewhere = world.read_text() + "# another editor\n"
    world.write_text(elsewhere)
    doc["rooms"][0]["type"] = "kitchen"
    status, out = post(url + "save", {"world": doc, "version": loaded})
    assert status == 409 and out["saved"] is False
    assert out["errors"] == [f"{world}: changed on disk since the page loaded it"]
    assert world.read_text() == elsewhere and out["version"] == file_version(world) != loaded
    status, out = post(url + "save", {"world": doc, "version": out["version"]})
    assert status == 200 and out["saved"] and out["version"] == file_version(world)
    assert load_world(world).rooms[0].type == "kitchen" and "# another editor" not in world.read_text()
    # the page's next save is against the digest this save returned: no conflict with itself
    doc["rooms"][1]["type"] = "bedroom"
    assert post(url + "save", {"world": doc, "version": out["version"]})[0] == 200


def test_check_and_merge(served):
    world, url = served
    doc = json.loads(get(url + "data")[1])["world"]
    status, out = post(url + "check", {"world": doc})
    assert status == 200 and out["errors"] == []
    status, out = post(url + "merge", {"world": doc, "a": 0, "b": 1})
    assert status == 200
    merged = out["world"]
    assert len(merged["rooms"]) == 1 and merged["rooms"][0]["id"] == doc["rooms"][0]["id"]
    status, out = post(url + "check", {"world": merged})
    assert out["errors"] == [], out
    assert post(url + "save", {"world": merged}) == (200, {"saved": True, "errors": [], "version": file_version(world)})
    w = load_world(world)
    # the one room holds the free cells of both
    assert (w.room_labels[w.map.free] == 0).mean() > 0.99
    status, out = post(url + "merge", {"world": doc, "a": 0, "b": 0})
    assert status == 400 and "two different room indices" in out["errors"][0]


def test_edit_refuses_a_missing_world(tmp_path):
    from objsearch_cli.world_init_cmd import edit

    r = CliRunner().invoke(edit, [str(tmp_path / "nope.yaml")])
    assert r.exit_code == 1 and "nope.yaml: world file not found" in r.output


def _browser():
    """(chromium, chromedriver) paths, or None with the reason."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return None, "selenium is not installed (pip install selenium)"
    chrome = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    driver = shutil.which("chromedriver")
    if not chrome or not driver:
        return None, "no headless browser: install Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)"
    return (chrome, driver), None


def test_page_in_a_headless_browser(served):
    """Open, label a room, draw a table, drag it, turn it, drag a footprint, delete another, save,
    reload; the saved file against numbers worked out here from the drags' pixel offsets."""
    import math

    paths, why = _browser()
    if paths is None:
        pytest.skip(why)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait
    from selenium.webdriver.support import expected_conditions as EC

    world, url = served
    # two footprint objects in the right room: one to drag, one to delete
    doc = yaml.safe_load(world.read_text())
    chair = [[2.6, 0.4], [3.0, 0.4], [3.0, 0.8], [2.6, 0.8]]
    doc["objects"] = [{"id": "chair_1", "class": "chair", "confidence": 1.0, "footprint": chair},
                      {"id": "bin_1", "class": "trash can", "confidence": 1.0,
                       "footprint": [[3.6, 1.6], [3.9, 1.6], [3.9, 1.9], [3.6, 1.9]]}]
    world.write_text(yaml.safe_dump(doc, sort_keys=False))
    opts = webdriver.ChromeOptions()
    opts.binary_location = paths[0]
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,900"):
        opts.add_argument(a)
    driver = webdriver.Chrome(service=Service(paths[1]), options=opts)
    try:
        driver.get(url)
        wait = WebDriverWait(driver, 20)
        wait.until(lambda d: d.find_element(By.ID, "status").text == "loaded")
        rooms = driver.find_elements(By.CSS_SELECTOR, "polygon.room")
        assert len(rooms) == 2
        svg = driver.find_element(By.ID, "map")
        # metres per screen pixel, from the map's size (43 cells of 0.1 m) and the drawing's width
        m_per_px = 4.3 / driver.execute_script("return arguments[0].getBoundingClientRect().width", svg)
        # label the first room
        driver.execute_script("arguments[0].dispatchEvent(new MouseEvent('click', {bubbles: true}))", rooms[0])
        box = driver.find_element(By.ID, "room-type")
        box.clear()
        box.send_keys("kitchen")
        driver.find_element(By.ID, "set-type").click()
        # draw a table: class, size, then a click on the map
        cls = driver.find_element(By.ID, "obj-class")
        cls.clear()
        cls.send_keys("dining table")
        driver.find_element(By.ID, "add-object").click()
        # the click lands a quarter across and half-way down: in the left room, at (1.075, 1.1)
        driver.execute_script(
            "const r = arguments[0].getBoundingClientRect();"
            "arguments[0].dispatchEvent(new MouseEvent('click', {bubbles: true,"
            " clientX: r.left + 0.25 * r.width, clientY: r.top + 0.5 * r.height}))", svg)
        assert driver.find_element(By.ID, "obj-id").text == "dining_table_3"  # the new object is selected

        def obj(object_id):
            return driver.find_element(By.CSS_SELECTOR, f'polygon.object[data-id="{object_id}"]')

        # drag it 40 px right and 30 px down: +x, -y in the map frame
        ActionChains(driver).click_and_hold(obj("dining_table_3")).move_by_offset(40, 30).release().perform()
        wait.until(lambda d: d.find_element(By.ID, "status").text.startswith("moved dining_table_3"))
        # turn it: yaw 30 degrees in the field; then R and Shift+R (+15, -15) leave it there
        yaw = driver.find_element(By.ID, "obj-yaw")
        yaw.clear()
        yaw.send_keys("30", Keys.ENTER)
        ActionChains(driver).click(obj("dining_table_3")).send_keys("r").perform()
        assert yaw.get_attribute("value") == "45"
        ActionChains(driver).key_down(Keys.SHIFT).send_keys("r").key_up(Keys.SHIFT).perform()
        assert yaw.get_attribute("value") == "30"
        assert "selected" in obj("dining_table_3").get_attribute("class")
        # a footprint: dragged (every point moves), then another deleted with the Delete key
        ActionChains(driver).click_and_hold(obj("chair_1")).move_by_offset(40, 40).release().perform()
        wait.until(lambda d: d.find_element(By.ID, "status").text.startswith("moved chair_1"))
        ActionChains(driver).click(obj("bin_1")).perform()
        assert driver.find_element(By.ID, "obj-yaw").get_attribute("disabled")  # a footprint is not turned
        ActionChains(driver).send_keys(Keys.DELETE).perform()
        assert not driver.find_elements(By.CSS_SELECTOR, 'polygon.object[data-id="bin_1"]')
        # the home, by a click in the right room
        driver.find_element(By.ID, "set-home").click()
        driver.execute_script(
            "const r = arguments[0].getBoundingClientRect();"
            "arguments[0].dispatchEvent(new MouseEvent('click', {bubbles: true,"
            " clientX: r.left + 0.75 * r.width, clientY: r.top + 0.5 * r.height}))", svg)
        wait.until(lambda d: d.find_element(By.ID, "findings").text == "no problems")
        # its heading, in degrees on the page: 90 = facing +y, drawn pointing up the screen
        heading = driver.find_element(By.ID, "home-yaw")
        heading.clear()
        heading.send_keys("90", Keys.TAB)
        line = driver.find_element(By.CSS_SELECTOR, "line.home-heading")
        dx = float(line.get_attribute("x2")) - float(line.get_attribute("x1"))
        dy = float(line.get_attribute("y2")) - float(line.get_attribute("y1"))
        assert dx == pytest.approx(0, abs=1e-4) and dy == pytest.approx(-16)  # yaw kept to 1e-6 rad
        # a footprint's box, on the user's word: a 1 x 0.5 m rectangle turned by 30 degrees
        c, s_ = math.cos(math.radians(30)), math.sin(math.radians(30))
        rect = [[2 + c * u - s_ * v, 1 + s_ * u + c * v] for u, v in ((-.5, -.25), (.5, -.25), (.5, .25), (-.5, .25))]
        # a room's label inside its polygon: for an L the corners' mean (1.67, 1.67) is outside it
        ell = [[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4]]
        lx, ly = driver.execute_script("return labelPoint(arguments[0])", ell)
        assert ly == pytest.approx(5 / 3) and lx == pytest.approx(0.5)  # the row y = 5/3 crosses x in [0, 1]
        b = driver.execute_script("return footprintBox(arguments[0])", rect)
        assert b == pytest.approx({"x": 2, "y": 1, "yaw": math.radians(30), "length": 1, "width": 0.5}, abs=1e-3)
        driver.find_element(By.ID, "save").click()
        wait.until(lambda d: d.find_element(By.ID, "status").text.startswith(("saved", "not saved")))
        assert driver.find_element(By.ID, "status").text == "saved"
        driver.refresh()
        wait.until(lambda d: d.find_element(By.ID, "status").text == "loaded")
        assert "1 kitchen" in driver.find_element(By.ID, "map").text
        assert len(driver.find_elements(By.CSS_SELECTOR, "polygon.object")) == 2
        leaving = "const e = new Event('beforeunload', {cancelable: true}); dispatchEvent(e); return e.defaultPrevented"
        assert driver.execute_script(leaving) is False  # nothing edited: leaving asks nothing
        # the file changes on disk while the page has it open: saving asks before overwriting
        elsewhere = world.read_text() + "# edited elsewhere\n"
        world.write_text(elsewhere)
        driver.execute_script("state.world.rooms[1].type = 'bedroom'; edited('type set')")
        assert driver.execute_script(leaving) is True  # an edit not saved: the browser asks
        driver.find_element(By.ID, "save").click()
        alert = wait.until(EC.alert_is_present())
        assert "changed on disk since the page loaded it" in alert.text and str(world) in alert.text
        alert.dismiss()
        wait.until(lambda d: d.find_element(By.ID, "status").text.startswith("not saved"))
        assert world.read_text() == elsewhere  # declined: the other edit stays
        driver.find_element(By.ID, "save").click()
        wait.until(EC.alert_is_present()).accept()
        wait.until(lambda d: d.find_element(By.ID, "status").text == "saved")
        assert driver.execute_script(leaving) is False
    finally:
        driver.quit()
    assert "# edited elsewhere" not in world.read_text()  # overwritten, as asked
    doc = yaml.safe_load(world.read_text())
    assert doc["rooms"][0]["type"] == "kitchen" and doc["rooms"][1]["type"] == "bedroom"
    tol = 0.005  # about a screen pixel here (900 px for 4.3 m); the page rounds to mm
    moved_chair, table = doc["objects"]
    assert moved_chair["id"] == "chair_1" and "box" not in moved_chair
    assert moved_chair["footprint"] == [[pytest.approx(x + 40 * m_per_px, abs=tol),
                                         pytest.approx(y - 40 * m_per_px, abs=tol)] for x, y in chair]
    assert table["class"] == "dining table" and table["box"]["length"] == 1.2 and table["box"]["width"] == 0.6
    assert table["box"]["x"] == pytest.approx(0.25 * 4.3 + 40 * m_per_px, abs=tol)
    assert table["box"]["y"] == pytest.approx(0.5 * 2.2 - 30 * m_per_px, abs=tol)
    assert table["box"]["yaw"] == pytest.approx(0.5236, abs=1e-4)  # 30 degrees
    assert doc["home"]["x"] == pytest.approx(0.75 * 4.3, abs=0.05) and doc["home"]["y"] == pytest.approx(1.1, abs=0.05)
    assert doc["home"]["yaw"] == pytest.approx(math.pi / 2, abs=1e-6)  # radians in the file
    w = load_world(world)
    assert w.object_room(w.objects[1]) == w.rooms[0].id and w.object_room(w.objects[0]) == w.rooms[1].id
