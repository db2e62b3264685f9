# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's modules import each other without a circle, and none uses the scripting API.

Read from the source (no Blender needed), counting imports inside functions too: an import hidden in
a function still makes a circle, it only defers the failure.
"""

import ast
from pathlib import Path

ADDON = Path(__file__).resolve().parents[2] / "addon"


def _graph():
    """{module: {add-on modules it imports}} for every module of addon/."""
    names = {p.stem for p in ADDON.glob("*.py")}
    graph = {}
    for path in ADDON.glob("*.py"):
        used = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module is None:
                    used |= {a.name for a in node.names if a.name in names}
                elif node.module.split(".")[0] in names:
                    used.add(node.module.split(".")[0])
        graph[path.stem] = used - {path.stem}
    return graph


def _cycle(graph):
    """One import circle as a list of modules, or None."""
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt, stack + [nxt])
                if found:
                    return found
        state[node] = "done"
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start, [start])
            if found:
                return found
    return None


def test_the_addon_modules_import_each_other_without_a_circle():
    graph = _graph()
    assert {"api", "operators", "overlay", "ui"} <= set(graph)  # the graph was read
    assert "photo_setup" in graph["operators"]
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_nothing_in_the_addon_depends_on_the_scripting_api():
    graph = _graph()
    users = sorted(m for m, used in graph.items() if "api" in used)
    assert users == [], users


def test_a_circle_would_be_found():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
