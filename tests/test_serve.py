"""The browser front end, end to end in real headless Chromium (Debian's chromium + chromedriver)."""

from __future__ import annotations

import json
import shutil
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import h5py
import numpy as np
import pytest

from olaf.data.hdf5 import decode_attr, iter_episodes
from olaf.errors import OlafError
from olaf.relabel import CHOSEN_GROUNDED
from olaf.serve import ServeConfig, page_relabel_critic, serve

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


def _start(config: ServeConfig) -> tuple[str, threading.Thread, object]:
    ready = threading.Event()
    thread = threading.Thread(target=serve, args=(config, ready), daemon=True)
    thread.start()
    assert ready.wait(120), "server did not start"
    server = ready.server  # type: ignore[attr-defined]
    return f"http://127.0.0.1:{server.server_address[1]}", thread, server


def _state(base: str) -> dict:
    with urllib.request.urlopen(base + "/api/state", timeout=10) as response:
        return json.loads(response.read())


def _post(url: str, body: dict, headers: dict | None = None) -> tuple[int, dict]:
    request = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                     headers={"Content-Type": "application/json", **(headers or {})})
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason="needs Debian's chromium and chromium-driver "
                    "(apt install chromium chromium-driver; .ci/run installs them)")
def test_browser_teach_session(can_policy: Path, can_demos: Path, tmp_path: Path) -> None:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    out = tmp_path / "people.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), demos=str(can_demos),
                                              port=0, hz=60.0, max_stops=2))
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1200,900",
                 f"--user-data-dir={tmp_path / 'chrome'}"):
        options.add_argument(flag)
    browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        status = lambda: browser.find_element(By.ID, "status").text  # noqa: E731
        step = lambda: int(browser.find_element(By.ID, "step").text)  # noqa: E731

        def until(condition, what: str, seconds: float = 60) -> None:
            try:
                WebDriverWait(browser, seconds, poll_frequency=0.1).until(lambda b: condition())
            except Exception:
                raise AssertionError(f"waiting for {what}: status {status()!r}, step {step()}, "
                                     f"error {browser.find_element(By.ID, 'error').text!r}") from None

        browser.get(base + "/")
        until(lambda: status() == "waiting", "the page")
        browser.find_element(By.ID, "start").click()
        until(lambda: status() == "running" and step() >= 20, "the robot to run")
        # the people's view: front + wrist cameras at 480x480 each, apart from the policy's 84x84
        from io import BytesIO

        from PIL import Image

        with urllib.request.urlopen(base + "/api/display.jpg", timeout=10) as response:
            assert response.headers["Content-Type"] == "image/jpeg"
            assert Image.open(BytesIO(response.read())).size == (960, 480)
        with urllib.request.urlopen(base + "/api/stream.mjpg", timeout=10) as stream:
            assert stream.headers["Content-Type"] == "multipart/x-mixed-replace; boundary=olafframe"
            head = stream.read(4096)
            assert head.startswith(b"--olafframe\r\nContent-Type: image/jpeg") and b"\xff\xd8" in head
        assert _state(base)["display_fps"] is not None
        # a second client cannot take over the robot this page drives (its Stop would be honoured)
        code, reply = _post(base + "/api/release", {})
        assert code == 409 and "another connection drives" in reply["error"]
        ActionChains(browser).send_keys(" ").perform()  # the space bar stops the robot
        until(lambda: status() == "stopped", "the stop")
        stopped_at = step()
        browser.find_element(By.ID, "correction").send_keys("Move to your left to get above the can.")
        browser.find_element(By.ID, "takeover").click()
        browser.find_element(By.ID, "send").click()
        # the read-back (the embedded critic, at the stop's state) shows before anything is used
        until(lambda: status() == "confirm", "the read-back")
        intent = browser.find_element(By.ID, "rb_intent").text
        move = browser.find_element(By.ID, "rb_move").text
        assert intent.startswith("left") and "(grounded rule); here: " in move, (intent, move)
        assert "left " in move.split("here: ")[1], move  # the pipeline's rule, with its action at the stop
        assert "waiting for you" in browser.find_element(By.ID, "corrections").text
        browser.save_screenshot(str(tmp_path / "readback.png"))
        browser.find_element(By.ID, "confirm").click()
        until(lambda: status() == "intervening", "the take-over")
        ActionChains(browser).key_down("a").pause(0.5).key_up("a").perform()  # drive to the robot's left
        browser.find_element(By.ID, "release").click()
        until(lambda: status() in ("running", "saved", "waiting"), "the release")
        browser.save_screenshot(str(tmp_path / "page.png"))
        # the robot runs the rest of its episode first (up to ~280 steps at 60 Hz): on a loaded 2-core
        # machine that took just over 60 s once (step 299 of 300 at the timeout), hence more time here
        until(lambda: int(browser.find_element(By.ID, "saved").text) == 1, "the episode to be saved", 180)
        until(lambda: "yes" in browser.find_element(By.ID, "corrections").text, "the correction list")
        assert browser.find_element(By.ID, "episodes").text.count("\n") == 1  # header + the saved episode
    finally:
        browser.quit()
        server.shutdown()
        thread.join(30)
    episodes = list(iter_episodes(out))
    assert len(episodes) == 1
    episode = episodes[0][1]
    table = episode.tables["corrections"]
    assert list(table["text"]) == ["Move to your left to get above the can."] and list(table["kind"]) == ["person"]
    stop = int(table["step"][0])
    assert abs(stop - stopped_at) <= 2
    labels, modes = episode.extras["intv_labels"], episode.action_modes
    assert (labels[stop - 15:stop] == -10).all() and (labels[:stop - 15] == 0).all()
    assert modes[stop] == 1 and (labels[modes == 1] == 1).all()
    driven = episode.actions[modes == 1]
    assert np.any(driven[:, 1] > 0) and np.allclose(driven[:, [0, 2, 3, 4, 5]], 0)  # only +y: the robot's left
    assert (tmp_path / "page.png").stat().st_size > 10_000
    (readback,) = episode.attrs["readbacks"]
    assert readback["used"] and readback["step"] == stop and readback["text"] == list(table["text"])[0]


def test_the_pipeline_grounds_the_read_backs_reading() -> None:
    """What the page says back is what its pipeline applies: the read-back's critic relabels, where it
    reads an intent; the default where the read-back is off or writes actions; the oracle is refused."""
    from olaf.interact import make_reader

    for readback in ("embedded", "heads", "keyword"):
        assert page_relabel_critic(readback) == readback
    assert page_relabel_critic("none") is None and page_relabel_critic("openai") is None
    with pytest.raises(OlafError, match="not a person's words"):
        make_reader("oracle", 15)


def test_token_is_required_off_loopback(can_policy: Path, tmp_path: Path) -> None:
    with pytest.raises(OlafError, match="needs a token"):
        serve(ServeConfig(task="can", policy=str(can_policy), out=str(tmp_path / "a.hdf5"), host="0.0.0.0"))


def test_requests_without_the_token_are_refused(can_policy: Path, tmp_path: Path) -> None:
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(tmp_path / "b.hdf5"),
                                              readback="none", display=0,
                                              host="0.0.0.0", port=0, token="s3cret"))
    try:
        assert _post(base + "/api/start", {})[0] == 401
        with pytest.raises(urllib.error.HTTPError) as exc:
            urllib.request.urlopen(base + "/api/state", timeout=10)
        assert exc.value.code == 401
        code, reply = _post(base + "/api/stop", {}, {"Authorization": "Bearer s3cret"})
        assert code == 200 and reply["driver"]
        code, reply = _post(base + "/api/correct", {"text": "x" * 501}, {"Authorization": "Bearer s3cret",
                                                                         "X-Olaf-Driver": reply["driver"]})
        assert code == 400 and "at most 500" in reply["error"]
        with urllib.request.urlopen(base + "/?token=s3cret", timeout=10) as page:
            assert b"Teach the robot" in page.read()
    finally:
        server.shutdown()
        thread.join(30)
    time.sleep(0.1)


def test_page_pipeline_relabels_retrains_and_evaluates(can_policy: Path, can_demos: Path, tmp_path: Path) -> None:
    """Teach one episode through the page's API, then relabel -> retrain -> evaluate from it."""
    out = tmp_path / "c.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), demos=str(can_demos),
                                              port=0, hz=0, max_stops=1, epochs=1, eval_n=2, readback="keyword",
                                              display=0))

    def state() -> dict:
        with urllib.request.urlopen(base + "/api/state", timeout=10) as response:
            return json.loads(response.read())

    def until(condition, seconds: float = 120) -> dict:
        deadline = time.time() + seconds
        while time.time() < deadline:
            s = state()
            if condition(s):
                return s
            time.sleep(0.05)
        raise AssertionError(f"timed out; state {state()}")

    try:
        code, reply = _post(base + "/api/pipeline", {})
        assert code == 400 and "no episodes yet" in reply["error"]
        driver = {"X-Olaf-Driver": reply["driver"]}
        assert _post(base + "/api/start", {}, driver)[0] == 200
        until(lambda s: s["status"] == "running" and s["step"] >= 16)
        _post(base + "/api/stop", {}, driver)
        until(lambda s: s["status"] == "stopped")
        assert _post(base + "/api/confirm", {}, driver)[0] == 400  # nothing to confirm yet
        assert _post(base + "/api/correct", {"text": "Go to your right."}, driver)[0] == 200
        first = until(lambda s: s["status"] == "confirm")["readback"]
        # said as the page's pipeline will relabel: the grounded rule, with its action at the stop
        assert first["intent"] == "right, keep the gripper", first
        assert "(grounded rule); here: " in first["move"] and "right " in first["move"].split("here: ")[1], first
        # the person sees it is not what they meant and rephrases before anything is saved
        assert _post(base + "/api/correct", {"text": "Go down to the can."}, driver)[0] == 200
        second = until(lambda s: s["status"] == "confirm" and s["readback"]["text"] != "Go to your right.")
        assert second["readback"]["intent"] == "down, keep the gripper", second["readback"]
        assert [c["text"] for c in second["corrections"]] == ["Go to your right.", "Go down to the can."]
        assert _post(base + "/api/confirm", {}, driver)[0] == 200
        saved = until(lambda s: s["episodes"] == 1)
        assert [c["used"] for c in saved["corrections"]] == [False, True]
        assert saved["saved"] == [{"episode": 0, "steps": saved["saved"][0]["steps"], "stops": 1, "success": False}]
        assert _post(base + "/api/pipeline", {}, driver)[0] == 200
        final = until(lambda s: s["pipeline"].startswith(("done", "failed")), 300)
        assert final["pipeline"].startswith("done: 15 steps relabeled"), final["pipeline"]
        assert (tmp_path / "c_learned" / "policy" / "last.pt").exists()
        with h5py.File(tmp_path / "c_learned" / "relabeled.hdf5", "r") as f:  # the rule chosen on development seeds
            settings = decode_attr(f["data"].attrs["olaf_relabel"])
        assert {name: settings[name] for name in CHOSEN_GROUNDED} == dict(CHOSEN_GROUNDED)
        assert settings["critic"] == "keyword"  # the read-back's critic: what was said back is what was applied
        assert final["videos"], "the retrained policy's rollouts are offered to the page"
        with urllib.request.urlopen(base + "/api/video?name=" + final["videos"][0], timeout=10) as video:
            assert video.headers["Content-Type"] == "video/mp4" and len(video.read()) > 1000
        with pytest.raises(urllib.error.HTTPError) as exc:
            urllib.request.urlopen(base + "/api/video?name=../../etc/passwd", timeout=10)
        assert exc.value.code == 404
    finally:
        server.shutdown()
        thread.join(30)


def _raw(base: str, path: str, body: bytes, headers: dict) -> tuple[int, dict]:
    request = urllib.request.Request(base + path, data=body, method="POST", headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_hostile_requests_cost_neither_data_nor_control(can_policy: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """Bad characters, cross-site and rebinding requests, bad lengths, a watcher losing the Stop."""
    import http.client

    import olaf.serve

    out = tmp_path / "h.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), port=0, hz=0,
                                              readback="none", display=0,
                                              max_stops=1))
    port = server.server_address[1]

    def state(headers: dict | None = None) -> dict:
        request = urllib.request.Request(base + "/api/state", headers=headers or {})
        with urllib.request.urlopen(request, timeout=10) as response:
            return json.loads(response.read())

    def until(condition, seconds: float = 60) -> dict:
        deadline = time.time() + seconds
        while time.time() < deadline:
            if condition(s := state()):
                return s
            time.sleep(0.05)
        raise AssertionError(f"timed out; state {state()}")

    try:
        # a cross-site simple request (text/plain) and a foreign Origin cannot start the robot
        assert _raw(base, "/api/start", b"{}", {"Content-Type": "text/plain"})[0] == 403
        assert _raw(base, "/api/start", b"{}", {"Content-Type": "application/json",
                                                "Origin": "http://evil.example"})[0] == 403
        # DNS rebinding: a page served as evil.example reaching 127.0.0.1
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        connection.request("GET", "/api/state", headers={"Host": "evil.example"})
        assert connection.getresponse().status == 403
        connection.close()
        assert state()["status"] in ("idle", "waiting")
        # lengths: negative and non-numeric Content-Length are refused at once
        for length in ("-1", "abc"):
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            connection.putrequest("POST", "/api/start")
            connection.putheader("Content-Type", "application/json")
            connection.putheader("Content-Length", length)
            connection.endheaders()
            assert connection.getresponse().status == 400
            connection.close()
        deep = b"[" * 2000 + b"]" * 2000  # JSON nested deeper than the parser recurses
        assert _raw(base, "/api/start", deep, {"Content-Type": "application/json"})[0] == 400
        code, reply = _post(base + "/api/start", {}, {"Origin": f"http://127.0.0.1:{port}"})
        assert code == 200
        driver = {"X-Olaf-Driver": reply["driver"]}
        until(lambda s: s["status"] == "running" and s["step"] >= 16)
        # Stop from another page of the session is honoured, not refused
        assert _post(base + "/api/stop", {}, {"X-Olaf-Driver": "someone-else"})[0] == 200
        until(lambda s: s["status"] == "stopped")
        assert _post(base + "/api/keys", {"pressed": 5}, driver)[0] == 400
        for bad in ("move \u0000 left", "left \ud800", "a\x1bb"):
            code, reply = _post(base + "/api/correct", {"text": bad}, driver)
            assert code == 400 and "cannot be stored" in reply["error"], reply
        assert state()["status"] == "stopped" and "error" not in state()["status"]
        assert _post(base + "/api/correct", {"text": "Move to your left."}, driver)[0] == 200
        until(lambda s: s["episodes"] == 1)
        # a driver who only watches (polls) keeps the robot past the silence limit
        monkeypatch.setattr(olaf.serve, "DRIVER_TIMEOUT", 0.5)
        for _ in range(12):
            state(driver)
            time.sleep(0.1)
        assert _post(base + "/api/start", {}, {"X-Olaf-Driver": "someone-else"})[0] == 409
        assert _post(base + "/api/start", {}, driver)[0] == 200
    finally:
        server.shutdown()
        thread.join(30)
    episodes = list(iter_episodes(out))
    assert len(episodes) == 1 and list(episodes[0][1].tables["corrections"]["text"]) == ["Move to your left."]


def test_a_busy_port_fails_in_one_line_and_leaves_the_dataset_alone(can_policy: Path, tmp_path: Path) -> None:
    import socket

    out = tmp_path / "keep.hdf5"
    out.write_bytes(b"an earlier session's data")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        with pytest.raises(OlafError, match=f"cannot serve on 127.0.0.1:{port}"):
            serve(ServeConfig(task="can", policy=str(can_policy), out=str(out), port=port, overwrite=True))
    assert out.read_bytes() == b"an earlier session's data"


def test_route_fuzz_gets_an_answer_every_time(can_policy: Path, tmp_path: Path) -> None:
    """Bounded fuzz (fixed seed, 400 requests): random routes, methods, headers and bodies. Every
    request gets a JSON answer with a 2xx/4xx status (no dropped connection, no 500), and the
    session still answers afterwards; whatever episodes it saved are valid."""
    import http.client

    from olaf.data.validate import check_dataset

    out = tmp_path / "fuzz.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), port=0, hz=0,
                                              readback="none", display=0,
                                              max_stops=1))
    port = server.server_address[1]
    rng = np.random.default_rng(0)
    routes = ["/api/start", "/api/stop", "/api/correct", "/api/confirm", "/api/keys", "/api/release", "/api/state",
              "/api/frame.png",
              "/api/video", "/", "/api/nope", "/../etc/passwd"]
    bodies = [b"", b"{}", b"[]", b"null", b'"text"', b"{", b"\xff\xfe", b'{"text": 5}', b'{"text": "go left"}',
              b'{"text": "\\u0000"}', b'{"pressed": "w"}', b'{"pressed": [1, 2]}', b'{"pressed": ["left"]}',
              b'{"gripper_closed": "yes"}', b'{"take_over": [1]}', b"[" * 1500 + b"]" * 1500]
    statuses = []
    try:
        for _ in range(400):
            method = "GET" if rng.random() < 0.3 else "POST"
            body = bodies[rng.integers(len(bodies))] if method == "POST" else b""
            headers = {"Content-Type": rng.choice(["application/json", "text/plain", "application/json; charset=x"])}
            if rng.random() < 0.2:
                headers["X-Olaf-Driver"] = rng.choice(["", "x" * 200, "driver"])
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
            path = routes[rng.integers(len(routes))] + rng.choice(["", "?name=../../x", "?token=&a=%ff"])
            connection.request(method, path, body=body, headers=headers)
            response = connection.getresponse()
            payload = response.read()
            connection.close()
            statuses.append(response.status)
            assert response.status < 500, (method, path, body[:40], payload[:200])
        with urllib.request.urlopen(base + "/api/state", timeout=10) as response:
            assert response.status == 200 and "status" in json.loads(response.read())
    finally:
        server.shutdown()
        thread.join(30)
    import collections

    print(f"\nroute fuzz: 400 requests, statuses {dict(sorted(collections.Counter(statuses).items()))}")
    assert len(statuses) == 400 and {200, 400, 404} <= set(statuses)
    if out.exists():
        check_dataset(out)


@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER and shutil.which("espeak-ng")),
                    reason="needs Debian's chromium, chromium-driver and espeak-ng")
def test_browser_push_to_talk(can_policy: Path, tmp_path: Path, speak) -> None:
    """Speak through Chromium's fake microphone (an espeak-ng recording), see the transcript, send
    it, see the read-back, use it: the episode is saved with the spoken words."""
    from olaf.users import speech

    if not speech.available()[0]:
        pytest.skip(speech.available()[1])
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    wav = tmp_path / "spoken.wav"
    speak("Move to your left to get above the can.", wav, pad_seconds=3.0)
    out = tmp_path / "spoken.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), port=0, hz=60.0,
                                              max_stops=1, display=0, readback="keyword"))
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1200,900",
                 "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
                 f"--use-file-for-fake-audio-capture={wav}", f"--user-data-dir={tmp_path / 'chrome'}"):
        options.add_argument(flag)
    browser = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        wait = WebDriverWait(browser, 90, poll_frequency=0.1)
        status = lambda: browser.find_element(By.ID, "status").text  # noqa: E731
        browser.get(base + "/")
        wait.until(lambda b: status() == "waiting")
        browser.find_element(By.ID, "start").click()
        wait.until(lambda b: status() == "running" and int(browser.find_element(By.ID, "step").text) >= 20)
        ActionChains(browser).send_keys(" ").perform()
        wait.until(lambda b: status() == "stopped")
        talk = browser.find_element(By.ID, "talk")
        ActionChains(browser).click_and_hold(talk).pause(3.5).release(talk).perform()
        wait.until(lambda b: "heard" in browser.find_element(By.ID, "talk_status").text
                   or "error" in browser.find_element(By.ID, "talk_status").text.lower())
        heard = browser.find_element(By.ID, "correction").get_attribute("value")
        assert "left" in heard.lower() and "can" in heard.lower(), (heard, browser.find_element(
            By.ID, "talk_status").text)
        browser.find_element(By.ID, "send").click()
        wait.until(lambda b: status() == "confirm")
        assert browser.find_element(By.ID, "rb_intent").text.startswith("left")
        browser.find_element(By.ID, "confirm").click()
        wait.until(lambda b: int(browser.find_element(By.ID, "saved").text) == 1)
    finally:
        browser.quit()
        server.shutdown()
        thread.join(30)
    (_, episode), = list(iter_episodes(out))
    assert list(episode.tables["corrections"]["text"]) == [heard]


def test_stop_halts_teleoperation_and_silent_keys_expire(can_policy: Path, tmp_path: Path) -> None:
    """A driver page that goes silent holding a key moves the arm for a fraction of a second, not
    until someone intervenes; another page's Stop halts the keys it holds, even re-sent, until they
    are let go."""
    from olaf.users.human import KEY_TIMEOUT

    out = tmp_path / "teleop.hdf5"
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(out), port=0, hz=20.0,
                                              readback="none", display=0, max_stops=2))

    def until(condition, seconds: float = 60) -> dict:
        deadline = time.time() + seconds
        while time.time() < deadline:
            if condition(s := _state(base)):
                return s
            time.sleep(0.05)
        raise AssertionError(f"timed out; state {_state(base)}")

    silence = 2.5  # seconds: several times the key timeout
    try:
        code, reply = _post(base + "/api/start", {})
        assert code == 200
        driver = {"X-Olaf-Driver": reply["driver"]}
        until(lambda s: s["status"] == "running" and s["step"] >= 16)
        assert _post(base + "/api/stop", {}, driver)[1]["stopped"] is True
        until(lambda s: s["status"] == "stopped")
        assert _post(base + "/api/correct", {"text": "Go up.", "take_over": True}, driver)[0] == 200
        until(lambda s: s["status"] == "intervening")
        first = _post(base + "/api/keys", {"pressed": ["up"]}, driver)[1]["step"]
        time.sleep(silence)  # the page goes silent, the key still held
        silent = _state(base)
        assert silent["pressed"] == []
        assert _post(base + "/api/keys", {"pressed": ["down"]}, driver)[0] == 200
        code, reply = _post(base + "/api/stop", {}, {"X-Olaf-Driver": "another-page"})
        assert code == 200 and reply["stopped"] is True and reply["pressed"] == [] and reply["halted"] is True
        halted_from = reply["step"]
        for _ in range(15):  # the driver's page still holds the key and re-sends it: it moves nothing
            _post(base + "/api/keys", {"pressed": ["down"]}, driver)
            time.sleep(0.1)
        halted = _state(base)
        assert halted["pressed"] == [] and halted["halted"] is True
        assert _post(base + "/api/keys", {"pressed": []}, driver)[0] == 200
        assert _post(base + "/api/release", {}, driver)[0] == 200
        until(lambda s: s["status"] == "running")
        assert _post(base + "/api/stop", {}, driver)[0] == 200
        until(lambda s: s["status"] == "stopped")
        assert _post(base + "/api/correct", {"text": "Go left."}, driver)[0] == 200
        until(lambda s: s["episodes"] == 1)
    finally:
        server.shutdown()
        thread.join(30)
    ((_, episode),) = list(iter_episodes(out))
    driven = episode.actions[episode.action_modes == 1]
    up, down = int((driven[:, 2] > 0).sum()), int((driven[:, 2] < 0).sum())
    silent_steps, halted_steps = silent["step"] - first, halted["step"] - halted_from
    assert silent_steps >= 5 and halted_steps >= 3, (silent_steps, halted_steps)  # the arm was stepping
    # held for KEY_TIMEOUT of the silence (and a request's latency), then still
    assert up <= 1 + silent_steps * (KEY_TIMEOUT + 0.5) / silence, (up, silent_steps)
    assert down <= 1, f"the arm went down for {down} of {halted_steps} steps after another page's Stop"


def test_a_silent_connection_is_closed(can_policy: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import socket

    import olaf.serve

    monkeypatch.setattr(olaf.serve, "CONNECTION_TIMEOUT", 1.0)
    base, thread, server = _start(ServeConfig(task="can", policy=str(can_policy), out=str(tmp_path / "c.hdf5"),
                                              port=0, readback="none", display=0))
    try:
        stalls = [b"", b"POST /api/start HTTP/1.1\r\nHost: 127.0.0.1\r\n",  # never asks / never ends its headers
                  b"POST /api/start HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 100\r\n\r\n{"]  # never sends the body it announced
        for stall in stalls:
            with socket.create_connection(("127.0.0.1", server.server_address[1]), timeout=8) as client:
                client.sendall(stall)
                start = time.monotonic()
                try:
                    while client.recv(4096):
                        pass
                except TimeoutError:
                    pytest.fail(f"the server kept a silent connection open ({stall[:30]!r})")
                assert time.monotonic() - start < 5
        assert _state(base)["status"] in ("idle", "waiting")  # and it still answers
    finally:
        server.shutdown()
        thread.join(30)


def test_sigterm_ends_serve_like_ctrl_c(can_policy: Path, tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys

    out = tmp_path / "t.hdf5"
    process = subprocess.Popen([sys.executable, "-m", "olaf.cli", "serve", "--task", "can", "--policy", str(can_policy),
                                "--out", str(out), "--port", "0", "--readback", "none", "--display", "0"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        assert line.startswith("olaf serve: http://"), line + process.stderr.read()
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert f"saved 0 episodes to {out}" in stdout and "Traceback" not in stderr
    assert out.exists() and not out.with_name(out.name + ".parts").exists()  # folded into one file
