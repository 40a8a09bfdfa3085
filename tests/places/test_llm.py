"""The LLM ranker against a small OpenAI-compatible server this test starts on 127.0.0.1."""

import json
import re
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from intellimove.core.errors import IntelliMoveError
from intellimove.core.semantic_map import Room
from intellimove.places.llm import LLMRanker, parse_answer
from intellimove.places.rankers import PriorsRanker

ROOMS = [Room(1, "kitchen 1", "kitchen", (0.0, 0.0), 10.0), Room(2, "bathroom 1", "bathroom", (0.0, 0.0), 5.0),
         Room(3, "bedroom 1", "bedroom", (0.0, 0.0), 12.0)]


class FakeChat:
    """What the fake server answers: ``reply(request_json) -> (status, body, delay_s)``."""

    def __init__(self):
        self.requests = []
        self.reply = lambda req: (200, completion({"scores": {"room:2": 0.8, "room:1": 0.2}}), 0.0)


def completion(content) -> dict:
    text = content if isinstance(content, str) else json.dumps(content)
    return {"id": "x", "object": "chat.completion", "choices": [{"index": 0, "message": {
        "role": "assistant", "content": text}, "finish_reason": "stop"}]}


@pytest.fixture
def server():
    chat = FakeChat()

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self):
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            chat.requests.append({"path": self.path, "auth": self.headers.get("Authorization"), "body": body})
            status, reply, delay = chat.reply(body)
            time.sleep(delay)
            data = (reply if isinstance(reply, str) else json.dumps(reply)).encode()
            try:
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)
            except (BrokenPipeError, ConnectionResetError):
                pass

        def log_message(self, *args):
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    chat.url = f"http://127.0.0.1:{httpd.server_address[1]}/v1"
    yield chat
    httpd.shutdown()
    httpd.server_close()


def ranker(chat, **kw):
    return LLMRanker(base_url=chat.url, model="tiny", api_key="k3y", timeout=kw.pop("timeout", 2.0),
                     fallback=PriorsRanker(vectors=None), **kw)


def test_valid_answer_ranks_and_is_cached(server):
    r = ranker(server)
    got = r.rank("toothbrush", ROOMS)
    assert got == [(2, pytest.approx(0.8)), (1, pytest.approx(0.2)), (3, 0.0)]
    req = server.requests[0]
    assert req["path"] == "/v1/chat/completions" and req["auth"] == "Bearer k3y"
    assert req["body"]["model"] == "tiny" and req["body"]["response_format"] == {"type": "json_object"}
    asked = json.loads(req["body"]["messages"][1]["content"])
    assert asked["object"] == "toothbrush" and [x["id"] for x in asked["rooms"]] == ["room:1", "room:2", "room:3"]
    assert r.rank("toothbrush", ROOMS) == got and len(server.requests) == 1  # cached
    assert r.fallbacks == 0 and r.last_error is None


@pytest.mark.parametrize(("reply", "error"), [
    (lambda req: (200, completion({"scores": {"room:9": 1.0}}), 0.0), "room:9"),
    (lambda req: (200, completion("the kitchen, probably"), 0.0), "not JSON"),
    (lambda req: (200, completion({"scores": {"room:1": 3}}), 0.0), r"\[0, 1\]"),
    (lambda req: (200, completion({"rooms": []}), 0.0), "no \"scores\""),
    (lambda req: (200, {"unexpected": True}, 0.0), "not a chat-completions response"),
    (lambda req: (500, {"error": "boom"}, 0.0), "HTTP 500"),
    (lambda req: (200, completion({"scores": {"room:1": 1.0}}), 1.5), "timed out"),
])
def test_failures_fall_back_to_the_offline_ranker(server, reply, error):
    server.reply = reply
    r = ranker(server, timeout=0.5)
    got = r.rank("toilet", ROOMS)
    assert got == PriorsRanker(vectors=None).rank("toilet", ROOMS)  # the fallback's answer
    assert r.fallbacks == 1
    assert re.search(error, r.last_error), r.last_error


def test_no_server_falls_back(server):
    r = LLMRanker(base_url="http://127.0.0.1:9/v1", model="m", timeout=0.5, fallback=PriorsRanker(vectors=None))
    assert r.rank("toilet", ROOMS)[0][0] == 2 and r.fallbacks == 1


def test_configuration_errors(monkeypatch):
    monkeypatch.delenv("INTELLIMOVE_LLM_BASE_URL", raising=False)
    monkeypatch.delenv("INTELLIMOVE_LLM_MODEL", raising=False)
    with pytest.raises(IntelliMoveError, match="INTELLIMOVE_LLM_BASE_URL and INTELLIMOVE_LLM_MODEL"):
        LLMRanker()
    monkeypatch.setenv("INTELLIMOVE_LLM_BASE_URL", "ftp://127.0.0.1/v1")
    monkeypatch.setenv("INTELLIMOVE_LLM_MODEL", "m")
    with pytest.raises(IntelliMoveError, match="must start with http"):
        LLMRanker()
    monkeypatch.setenv("INTELLIMOVE_LLM_BASE_URL", "http://127.0.0.1:1/v1")
    monkeypatch.setenv("INTELLIMOVE_LLM_TIMEOUT", "soon")
    with pytest.raises(IntelliMoveError, match="INTELLIMOVE_LLM_TIMEOUT must be seconds"):
        LLMRanker()


def test_parse_answer_accepts_bare_ids_and_code_fences():
    body = json.dumps(completion('```json\n{"scores": {"1": 0.5, "3": 0.5}}\n```'))
    assert parse_answer(body, ROOMS) == [(1, 0.5), (3, 0.5), (2, 0.0)]
