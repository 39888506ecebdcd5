"""The runner (harness.py) and the rule it serves: Blender scenarios are functions in
scenarios/*.py, never Python code in string literals; bpy never enters the pytest process."""

import ast
import glob
import os
import re
import sys

import harness
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))

# Nodes that make a string literal parsed as Python look like a program, not a name or a
# CLI argument such as "Bend=0.5".
CODE_NODES = (ast.Call, ast.Import, ast.ImportFrom, ast.FunctionDef, ast.ClassDef, ast.For,
              ast.While, ast.With, ast.If, ast.Try, ast.Raise, ast.Return, ast.Lambda)


def blender_files():
    return sorted(glob.glob(os.path.join(HERE, "**", "*.py"), recursive=True))


def docstrings(tree):
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                found.add(id(first.value))
    return found


def looks_like_code(text):
    try:
        tree = ast.parse(text)
    except (SyntaxError, ValueError):
        return False
    return len(tree.body) > 1 or any(isinstance(n, CODE_NODES) for n in ast.walk(tree))


def code_strings(path):
    """(line, first line of the string) of every non-docstring literal that is Python code."""
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), filename=path)
    skip = docstrings(tree)
    return [(node.lineno, node.value.strip().splitlines()[0])
            for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in skip and looks_like_code(node.value)]


def run_calls(path):
    """(line, first argument node) of every `<something>.run(...)` call in the file."""
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), filename=path)
    return [(node.lineno, node.args[0] if node.args else None) for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr == "run" and isinstance(node.func.value, ast.Name)
            and node.func.value.id in ("blender", "b", "self")]


@pytest.mark.parametrize("path", blender_files(), ids=lambda p: os.path.relpath(p, HERE))
def test_no_blender_code_in_string_literals(path):
    found = code_strings(path)
    assert not found, "{} holds Python code in string literals: {}".format(
        os.path.relpath(path, HERE), found)


def test_the_code_string_check_can_fail():
    # Scenarios the way they were written before: code in a SETUP string and a snippet.
    old_style = os.path.join(HERE, "data", "old_style_test.py.txt")
    assert [line for line, _ in code_strings(old_style)] == [1, 7]
    assert not looks_like_code("Bend=0.5") and not looks_like_code("logexp_morph.factor")


def test_every_run_names_an_existing_scenario():
    calls = [(path, line, arg) for path in blender_files() for line, arg in run_calls(path)]
    assert len(calls) > 40  # the check sees the tests' calls
    for path, line, arg in calls:
        where = "{}:{}".format(os.path.relpath(path, HERE), line)
        assert isinstance(arg, ast.Constant) and isinstance(arg.value, str), (
            where + ": blender.run takes a scenario name 'module.function'")
        harness.check_scenario_name(arg.value)  # AssertionError says what is missing


def test_unknown_scenarios_are_refused_before_blender_starts():
    for name, phrase in (("morph.no_such_scenario", "has no function"),
                         ("nomodule.x", "no scenario module"),
                         ("morph.two words", "module.function")):
        with pytest.raises(AssertionError, match=phrase):
            harness.check_scenario_name(name)


def test_pytest_never_imports_bpy_or_the_scenarios():
    assert "bpy" not in sys.modules
    assert not [m for m in sys.modules if m == "scenarios" or m.startswith("scenarios.")]


def test_run_reports_errors(blender):
    with pytest.raises(AssertionError, match="boom from Blender"):
        blender.run("runner_checks.raises", message="boom from Blender")
    with pytest.raises(AssertionError, match="result"):
        blender.run("runner_checks.returns_no_dict")


def test_a_failing_scenario_shows_its_file_and_line(blender):
    path = os.path.join(HERE, "scenarios", "runner_checks.py")
    with open(path, encoding="utf-8") as fh:
        line = next(n for n, text in enumerate(fh, 1) if "# the traceback line" in text)
    with pytest.raises(AssertionError) as err:
        blender.run("runner_checks.raises", message="traced")
    assert re.search(r'File "[^"]*scenarios/runner_checks\.py", line {}, in raises'.format(line),
                     str(err.value)), str(err.value)[-2000:]
