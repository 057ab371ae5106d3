"""A fake Hugging Face Hub on localhost: just enough of the API for snapshot_download, serving a
folder as a dataset repo and recording every path it is asked for, and for upload_file of a small
(non-LFS) file: preupload, then a commit that writes the file into the repo folder."""

import base64
import hashlib
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlparse

COMMIT = "fedcba9876543210fedcba9876543210fedcba98"


class FakeHub:
    def __init__(self, repos: dict[str, Path]):
        self.repos = {k: Path(v) for k, v in repos.items()}
        self.requests: list[str] = []
        self.commits: list[dict] = []  # {"repo", "summary", "files": {path: bytes}, "authorization"}
        hub = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_HEAD(self):
                hub._serve(self, body=False)

            def do_GET(self):
                hub._serve(self, body=True)

            def do_POST(self):
                hub._post(self)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()

    def _files(self, repo: str) -> list[Path]:
        root = self.repos[repo]
        return sorted(p for p in root.rglob("*") if p.is_file())

    def _send(self, handler, status, payload: bytes, headers: dict, body: bool):
        handler.send_response(status)
        for k, v in headers.items():
            handler.send_header(k, v)
        handler.send_header("Content-Length", str(len(payload)))
        handler.end_headers()
        if body:
            handler.wfile.write(payload)

    def _json(self, handler, data, body):
        self._send(handler, 200, json.dumps(data).encode(), {"Content-Type": "application/json"}, body)

    def _post(self, handler):
        path = unquote(urlparse(handler.path).path)
        self.requests.append(f"POST {path}")
        payload = handler.rfile.read(int(handler.headers.get("Content-Length") or 0))
        parts = path.strip("/").split("/")
        if path == "/api/validate-yaml":  # huggingface-hub checks a README's metadata before committing it
            return self._json(handler, {"errors": [], "warnings": []}, True)
        repo = "/".join(parts[2:4]) if len(parts) >= 6 else ""
        if parts[:2] != ["api", "datasets"] or repo not in self.repos:
            return self._send(handler, 404, b'{"error": "Repository not found"}',
                              {"X-Error-Code": "RepoNotFound", "Content-Type": "application/json"}, True)
        if parts[4] == "preupload":
            files = json.loads(payload)["files"]
            return self._json(handler, {"files": [{"path": f["path"], "uploadMode": "regular", "shouldIgnore": False}
                                                  for f in files]}, True)
        if parts[4] == "commit":
            lines = [json.loads(line) for line in payload.splitlines() if line.strip()]
            summary = next((x["value"].get("summary") for x in lines if x["key"] == "header"), None)
            files = {x["value"]["path"]: base64.b64decode(x["value"]["content"]) for x in lines if x["key"] == "file"}
            for name, data in files.items():
                (self.repos[repo] / name).write_bytes(data)
            self.commits.append({"repo": repo, "summary": summary, "files": files,
                                 "authorization": handler.headers.get("Authorization")})
            oid = hashlib.sha1(json.dumps(sorted(files)).encode() + str(len(self.commits)).encode()).hexdigest()
            return self._json(handler, {"commitUrl": f"{self.url}/datasets/{repo}/commit/{oid}", "commitOid": oid,
                                        "pullRequestUrl": None}, True)
        self._send(handler, 404, b"", {}, True)

    def _serve(self, handler, body: bool):
        path = unquote(urlparse(handler.path).path)
        self.requests.append(path)
        parts = path.strip("/").split("/")
        # /api/datasets/{org}/{name}/revision/{rev}  and  /api/datasets/{org}/{name}/tree/{rev}[/...]
        if parts[:2] == ["api", "datasets"] and len(parts) >= 6:
            repo = "/".join(parts[2:4])
            if repo not in self.repos:
                return self._send(handler, 404, b'{"error": "Repository not found"}',
                                  {"X-Error-Code": "RepoNotFound", "Content-Type": "application/json"}, body)
            root = self.repos[repo]
            if parts[4] == "revision":
                siblings = [{"rfilename": str(p.relative_to(root))} for p in self._files(repo)]
                return self._json(handler, {"id": repo, "sha": COMMIT, "siblings": siblings,
                                            "private": False, "disabled": False, "gated": False}, body)
            if parts[4] == "tree":
                entries = [{"type": "file", "path": str(p.relative_to(root)), "size": p.stat().st_size,
                            "oid": hashlib.sha1(p.read_bytes()).hexdigest()} for p in self._files(repo)]
                return self._json(handler, entries, body)
        # /datasets/{org}/{name}/resolve/{rev}/{file...}
        if parts[:1] == ["datasets"] and len(parts) >= 6 and parts[3] == "resolve":
            repo = "/".join(parts[1:3])
            file = self.repos.get(repo, Path("/nonexistent")) / "/".join(parts[5:])
            if not file.is_file():
                return self._send(handler, 404, b"", {"X-Error-Code": "EntryNotFound"}, body)
            data = file.read_bytes()
            etag = hashlib.sha1(data).hexdigest()
            return self._send(handler, 200, data, {"X-Repo-Commit": COMMIT, "ETag": f'"{etag}"',
                                                    "Content-Type": "application/octet-stream"}, body)
        self._send(handler, 404, b"", {}, body)
