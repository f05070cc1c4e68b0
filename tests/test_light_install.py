"""LIGHT INSTALL (issue 12): the wheel with only its core dependencies runs check, graph and lsp.

Builds the wheel from a copy of the source (``pip wheel --no-deps
--no-build-isolation``, offline), makes a fresh venv without pip, gives it
exactly the core dependency closure read from the wheel's own metadata
(linked from this environment's installed distributions, so no network),
installs the wheel with ``--no-deps --no-index``, and checks that

* ``hrcdsl check`` and ``hrcdsl graph --format dot`` work;
* ``hrcdsl lsp`` answers initialize and publishes diagnostics;
* torch, pybullet and pinocchio are not importable there, and ``hrcdsl run``
  / ``hrcdsl train`` exit 2 naming the extra to install.

About 20-40 s; marked ``slow``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TAPPING = str(ROOT / "examples" / "tapping.hrc")

pytestmark = pytest.mark.slow
packaging = pytest.importorskip("packaging.requirements")
from packaging.markers import default_environment  # noqa: E402
from packaging.requirements import Requirement  # noqa: E402
from packaging.utils import canonicalize_name  # noqa: E402


def _core_closure(requires: list[str]) -> dict[str, metadata.Distribution]:
    """The installed distributions needed by ``requires`` (no extras), recursively."""
    env = {**default_environment(), "extra": ""}
    found: dict[str, metadata.Distribution] = {}
    todo = list(requires)
    while todo:
        req = Requirement(todo.pop())
        if req.marker is not None and not req.marker.evaluate(env):
            continue
        name = canonicalize_name(req.name)
        if name in found:
            continue
        dist = metadata.distribution(req.name)
        found[name] = dist
        todo.extend(dist.requires or [])
    return found


def _link_dist(dist: metadata.Distribution, site: Path) -> None:
    base = Path(str(dist.locate_file("")))
    for f in dist.files or []:
        rel = Path(str(f))
        if ".." in rel.parts or rel.suffix == ".pyc":
            continue
        src = base / rel
        dst = site / rel
        if not src.exists() or dst.exists():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.symlink_to(src)


@pytest.fixture(scope="module")
def light_venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("light")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (ROOT / name).exists():
            shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "hrcdsl", src / "hrcdsl",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    wheels = tmp / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "-w", str(wheels), str(src)],
        check=True, timeout=300,
    )
    (wheel,) = wheels.glob("hrcdsl-*.whl")
    with zipfile.ZipFile(wheel) as z:
        meta_name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        meta = z.read(meta_name).decode()
    requires = [ln.split(":", 1)[1].strip() for ln in meta.splitlines()
                if ln.startswith("Requires-Dist:") and "extra ==" not in ln]
    core = {Requirement(r).name for r in requires}
    assert core == {"lark", "numpy", "pygls", "lsprotocol"}, core
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    py = venv / "bin" / "python"
    site = Path(subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True).stdout.strip())
    for dist in _core_closure(requires).values():
        _link_dist(dist, site)
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet", "--no-deps",
         "--no-index", str(wheel)],
        check=True, timeout=300,
    )
    return venv


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _hrcdsl(venv: Path, *argv: str, **kw) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(venv / "bin" / "hrcdsl"), *argv], capture_output=True, text=True,
                          env=_env(), timeout=120, cwd="/", **kw)


def test_heavy_libraries_are_absent(light_venv):
    probe = "import importlib.util as u; print([m for m in ('torch', 'pybullet', 'pinocchio', " \
            "'scipy', 'matplotlib', 'hrcdsl') if u.find_spec(m)])"
    out = subprocess.run([str(light_venv / "bin" / "python"), "-c", probe], capture_output=True,
                         text=True, env=_env(), cwd="/", check=True).stdout
    assert out.strip() == "['hrcdsl']"


def test_check_and_graph_work(light_venv):
    check = _hrcdsl(light_venv, "check", TAPPING)
    assert check.returncode == 0, check.stderr
    graph = _hrcdsl(light_venv, "graph", "--format", "dot", TAPPING)
    assert graph.returncode == 0, graph.stderr
    assert graph.stdout.startswith("digraph")


@pytest.mark.parametrize(("argv", "extra"), [
    (["run", TAPPING], "hrcdsl[sim]"),
    (["train", "--data", "/tmp"], "hrcdsl[learn]"),
    (["dataset", "generate", "--out", "/tmp/never"], "hrcdsl[sim]"),
    (["study", TAPPING], "hrcdsl[study]"),
])
def test_heavy_commands_name_their_extra(light_venv, argv, extra):
    proc = _hrcdsl(light_venv, *argv)
    assert proc.returncode == 2
    assert f"pip install '{extra}'" in proc.stderr and "Traceback" not in proc.stderr


def _frame(msg: dict[str, object]) -> bytes:
    body = json.dumps({"jsonrpc": "2.0", **msg}).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def test_language_server_works(light_venv):
    uri = "file:///tmp/light.hrc"
    text = Path(TAPPING).read_text(encoding="utf-8") + "\nbehavior broken reach nowhere on arm\n"
    msgs = [
        {"id": 1, "method": "initialize",
         "params": {"processId": None, "rootUri": None, "capabilities": {}}},
        {"method": "initialized", "params": {}},
        {"method": "textDocument/didOpen", "params": {"textDocument": {
            "uri": uri, "languageId": "hrc", "version": 1, "text": text}}},
    ]
    proc = subprocess.Popen([str(light_venv / "bin" / "hrcdsl"), "lsp"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(), cwd="/")
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(b"".join(_frame(m) for m in msgs))
    proc.stdin.flush()
    seen: list[dict[str, object]] = []
    while not any(m.get("method") == "textDocument/publishDiagnostics" for m in seen):
        length = 0
        while (line := proc.stdout.readline()) not in (b"\r\n", b""):
            if line.lower().startswith(b"content-length:"):
                length = int(line.split(b":")[1])
        assert length, proc.stderr.read() if proc.poll() is not None else "no header"
        seen.append(json.loads(proc.stdout.read(length)))
    proc.stdin.write(_frame({"id": 2, "method": "shutdown"}) + _frame({"method": "exit"}))
    proc.stdin.close()
    assert proc.wait(30) == 0
    proc.stdout.close()
    proc.stderr.close()  # type: ignore[union-attr]
    init = next(m for m in seen if m.get("id") == 1)
    assert "capabilities" in init["result"]  # type: ignore[operator]
    diags = next(m for m in seen if m.get("method") == "textDocument/publishDiagnostics")
    assert diags["params"]["diagnostics"]  # type: ignore[index]
