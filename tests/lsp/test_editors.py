"""The editor integration files in editors/ are well-formed and agree with the language."""

import json
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from hrcdsl.lsp import analysis

EDITORS = Path(__file__).resolve().parents[2] / "editors"


def _patterns(node):
    if isinstance(node, dict):
        for key in ("match", "begin", "end"):
            if key in node:
                yield node[key]
        for v in node.values():
            yield from _patterns(v)
    elif isinstance(node, list):
        for v in node:
            yield from _patterns(v)


def _scope_of(grammar, word):
    """The scope the first matching top-level rule gives ``word`` (a rough tokenizer)."""
    for inc in grammar["patterns"]:
        rule = grammar["repository"][inc["include"].lstrip("#")]
        for r in rule.get("patterns", [rule]):
            if "match" in r and re.fullmatch(r["match"], word) and "name" in r:
                return r["name"]
    return None


def test_textmate_grammar_is_valid_and_covers_every_keyword():
    grammar = json.loads((EDITORS / "hrc.tmLanguage.json").read_text("utf-8"))
    assert grammar["scopeName"] == "source.hrc" and grammar["fileTypes"] == ["hrc"]
    for pat in _patterns(grammar):
        re.compile(pat)  # the patterns use only syntax Python and Oniguruma share
    for word in (*analysis.KEYWORDS, *analysis.PRIMITIVES):
        scope = _scope_of(grammar, word)
        assert scope is not None and not scope.startswith("variable"), (word, scope)
    assert _scope_of(grammar, "ID") == "variable.parameter.hrc"
    assert _scope_of(grammar, "% a comment") == "comment.line.percentage.hrc"
    assert _scope_of(grammar, "0.25") == "constant.numeric.hrc"


def test_vscode_extension_points_at_the_server_and_the_grammar():
    pkg = json.loads((EDITORS / "vscode" / "package.json").read_text("utf-8"))
    (lang,) = pkg["contributes"]["languages"]
    assert lang["extensions"] == [".hrc"]
    (gram,) = pkg["contributes"]["grammars"]
    assert gram["scopeName"] == "source.hrc" and gram["language"] == lang["id"]
    default = pkg["contributes"]["configuration"]["properties"]["hrcdsl.server.command"]["default"]
    assert default == ["hrcdsl", "lsp"]
    assert "hrc.tmLanguage.json" in pkg["scripts"]["postinstall"]
    conf = json.loads((EDITORS / "vscode" / "language-configuration.json").read_text("utf-8"))
    assert conf["comments"]["lineComment"] == "%"


def test_helix_config_parses():
    cfg = tomllib.loads((EDITORS / "helix" / "languages.toml").read_text("utf-8"))
    assert cfg["language"][0]["file-types"] == ["hrc"]
    assert cfg["language-server"]["hrcdsl"] == {"command": "hrcdsl", "args": ["lsp"]}


def test_neovim_and_emacs_start_hrcdsl_lsp():
    lua = (EDITORS / "nvim" / "hrcdsl.lua").read_text("utf-8")
    assert 'cmd = { "hrcdsl", "lsp" }' in lua and "vim.lsp.start" in lua
    el = (EDITORS / "emacs" / "hrc-mode.el").read_text("utf-8")
    assert '(hrc-mode . ("hrcdsl" "lsp"))' in el


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_vscode_extension_script_parses_and_postinstall_copies_the_grammar(tmp_path):
    ext = tmp_path / "editors" / "vscode"
    shutil.copytree(EDITORS / "vscode", ext)
    shutil.copy(EDITORS / "hrc.tmLanguage.json", tmp_path / "editors")
    subprocess.run(["node", "--check", "extension.js"], cwd=ext, check=True, timeout=60)
    pkg = json.loads((ext / "package.json").read_text("utf-8"))
    script = pkg["scripts"]["postinstall"]
    subprocess.run(script, shell=True, cwd=ext, check=True, timeout=60)
    copied = ext / "syntaxes" / "hrc.tmLanguage.json"
    assert copied.read_bytes() == (EDITORS / "hrc.tmLanguage.json").read_bytes()
