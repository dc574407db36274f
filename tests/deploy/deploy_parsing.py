"""Reading the deploy files the way their runtimes do, and the env variables the CLI reads.

No Docker engine, kubelet or systemd runs here, so each file is parsed into the command and
environment its runtime would use, and the tests run that command on this host.
"""

from __future__ import annotations

import ast
import json
import re
import shlex
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"
CLI = REPO / "service" / "cli"
ENV_NAME = re.compile(r"^(PLANSIDECAR|MOVEIT2)_[A-Z0-9_]+\Z")


def cli_env_names(*modules: str) -> set[str]:
    """Every env variable name a CLI module reads: its string constants shaped like one.

    Read from the source (not hard-coded here), so a renamed variable in serve.py shows up as
    a deploy file naming a variable nobody reads.
    """
    names: set[str] = set()
    for module in modules:
        tree = ast.parse((CLI / f"{module}.py").read_text())
        names |= {node.value for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and ENV_NAME.match(node.value)}
    return names


def env_names_in(text: str) -> set[str]:
    return set(re.findall(r"\b(?:PLANSIDECAR|MOVEIT2)_[A-Z0-9_]+\b", text))


# --- Dockerfile ---------------------------------------------------------------------------

def dockerfile_instructions(path: Path = DEPLOY / "Dockerfile") -> list[tuple[str, str]]:
    """``(INSTRUCTION, arguments)`` pairs, continuation lines joined, comments dropped."""
    out: list[tuple[str, str]] = []
    pending = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if line.startswith("#"):
            continue  # a comment inside a continued instruction
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        full = (pending + line).strip()
        pending = ""
        keyword, _, rest = full.partition(" ")
        out.append((keyword.upper(), rest.strip()))
    return out


def exec_form(arguments: str) -> list[str]:
    """A JSON-array (exec form) instruction argument; the shell form is refused."""
    value = json.loads(arguments)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value), arguments
    return value


def dockerfile_env(instructions: list[tuple[str, str]]) -> dict[str, str]:
    env: dict[str, str] = {}
    for keyword, rest in instructions:
        if keyword == "ENV":
            for item in shlex.split(rest):
                key, sep, value = item.partition("=")
                assert sep, f"ENV {rest!r}: use the KEY=value form"
                env[key] = value
    return env


def dockerfile_command(instructions: list[tuple[str, str]]) -> list[str]:
    entrypoint = next(exec_form(r) for k, r in instructions if k == "ENTRYPOINT")
    cmd = next((exec_form(r) for k, r in instructions if k == "CMD"), [])
    return entrypoint + cmd


def dockerfile_healthcheck(instructions: list[tuple[str, str]]) -> list[str]:
    rest = next(r for k, r in instructions if k == "HEALTHCHECK")
    _, _, command = rest.partition("CMD ")
    return exec_form(command.strip())


# --- docker compose -----------------------------------------------------------------------

_INTERPOLATION = re.compile(r"\$\{([A-Z0-9_]+)(?::?([-?])([^}]*))?\}")


def compose_interpolate(value: str, env: dict[str, str]) -> str:
    """Compose's ``${VAR}``, ``${VAR:-default}`` and ``${VAR:?error}`` against ``env``."""
    def one(match: re.Match[str]) -> str:
        name, kind, arg = match.group(1), match.group(2), match.group(3)
        if env.get(name):
            return env[name]
        if kind == "-":
            return arg
        if kind == "?":
            raise KeyError(f"{name} is required: {arg}")
        return ""

    return _INTERPOLATION.sub(one, value)


def compose() -> dict[str, Any]:
    return yaml.safe_load((DEPLOY / "docker-compose.yml").read_text())


# --- Kubernetes ---------------------------------------------------------------------------

def k8s_documents() -> list[dict[str, Any]]:
    docs = []
    for path in sorted((DEPLOY / "k8s").glob("*.yaml")):
        docs += [d for d in yaml.safe_load_all(path.read_text()) if d]
    return docs


def k8s_by_kind(kind: str) -> list[dict[str, Any]]:
    return [d for d in k8s_documents() if d.get("kind") == kind]


# --- systemd ------------------------------------------------------------------------------

def systemd_unit(path: Path = DEPLOY / "systemd" / "plansidecar.service") -> dict[str, list[tuple[str, str]]]:
    """Sections -> (key, value) in order; keys may repeat (Environment=)."""
    sections: dict[str, list[tuple[str, str]]] = {}
    current = None
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith(("#", ";")):
            continue
        if line.startswith("[") and line.endswith("]"):
            current = line[1:-1]
            sections.setdefault(current, [])
            continue
        key, sep, value = line.partition("=")
        assert sep and current, f"not a key=value line in a section: {raw!r}"
        sections[current].append((key.strip(), value.strip()))
    return sections


def systemd_environment(unit: dict[str, list[tuple[str, str]]]) -> dict[str, str]:
    env: dict[str, str] = {}
    for key, value in unit["Service"]:
        if key == "Environment":
            for item in shlex.split(value):
                name, _, v = item.partition("=")
                env[name] = v
    return env


def systemd_exec_start(unit: dict[str, list[tuple[str, str]]]) -> list[str]:
    values = [v for k, v in unit["Service"] if k == "ExecStart"]
    assert len(values) == 1, "one ExecStart"
    return shlex.split(values[0].lstrip("-@:+!"))
