# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The layers import one way: core <- io <- ros, core <- io <- study; the command lines use all."""

import ast
from pathlib import Path
import re
from typing import Optional

from conftest import ROOT
import pytest

pytestmark = pytest.mark.runtime

PACKAGE = ROOT / 'desk_ros'
# what each layer may import of desk_ros besides itself; every layer may use desk_ros.errors
ALLOWED = {
    'core': set(),
    'io': {'core'},
    'ros': {'core', 'io'},
    'study': {'core', 'io'},
}


def layer_of(path: Path) -> str:
    """Return the layer of a module file: its subpackage, or 'cli' for the top level."""
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else 'cli'


def desk_imports(path: Path) -> list:
    """Return (line, imported desk_ros module) of every import in a module, lazy ones included."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == 'desk_ros':
                found += [(node.lineno, f'desk_ros.{a.name}') for a in node.names]
            elif node.module.startswith('desk_ros.'):
                found.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith('desk_ros.')]
    return found


def imported_layer(module: str) -> str:
    part = module.split('.')[1]
    return part if part in ALLOWED else 'cli'


MODULES = sorted(p for p in PACKAGE.rglob('*.py') if layer_of(p) != 'cli')


@pytest.mark.parametrize('path', MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_layer_imports_only_the_layers_below_it(path):
    layer = layer_of(path)
    wrong = [
        f'{path.relative_to(PACKAGE)}:{line} imports {module}'
        for line, module in desk_imports(path)
        if module != 'desk_ros.errors'
        and imported_layer(module) != layer
        and imported_layer(module) not in ALLOWED[layer]
    ]
    assert not wrong, '\n'.join(wrong)


def test_every_layer_says_what_it_is_and_what_it_may_import():
    for layer in ALLOWED:
        doc = ast.get_docstring(ast.parse((PACKAGE / layer / '__init__.py').read_text()))
        assert doc and 'import' in doc, f'desk_ros/{layer}/__init__.py'


def test_the_checker_sees_a_forbidden_import(tmp_path):
    """The rule is not vacuous: a core module importing the study is caught."""
    crafted = PACKAGE / 'core' / 'recognizer.py'
    assert ('core', 'study') == (layer_of(crafted), imported_layer('desk_ros.study.dataset'))
    bad = tmp_path / 'bad.py'
    bad.write_text('def f():\n    from desk_ros.study.dataset import build\n')
    assert desk_imports(bad) == [(2, 'desk_ros.study.dataset')]


def commands() -> dict[str, str]:
    """Return each command's module (``desk_ros.train``) by name, as setup.py installs them."""
    entries = re.findall(r"'(\w+) = (desk_ros[\w.]*):main'", (ROOT / 'setup.py').read_text())
    return dict(entries)


COMMANDS = commands()


def test_setup_py_installs_the_commands_the_rule_below_checks():
    assert {'train', 'convert', 'evaluate', 'pipeline', 'recognizer'} <= set(COMMANDS)


@pytest.mark.parametrize('name', sorted(COMMANDS))
def test_a_command_imports_no_other_command(name):
    """What two commands share lives in a layer (or a shared options module), not in either."""
    module = COMMANDS[name]
    path = ROOT / (module.replace('.', '/') + '.py')
    others = set(COMMANDS.values()) - {module}
    wrong = [f'{module}:{line} imports {m}' for line, m in desk_imports(path) if m in others]
    assert not wrong, '\n'.join(wrong)


THIN_COMMAND_LINES = 200  # a command parses its line and calls a layer: no more than this


@pytest.mark.parametrize('name', sorted(set(COMMANDS) - {'recognizer'}))
def test_a_command_line_module_stays_thin(name):
    """Its work is in a layer (the recognizer is the ROS shell's node, not a command line)."""
    path = ROOT / (COMMANDS[name].replace('.', '/') + '.py')
    lines = len(path.read_text(encoding='utf-8').splitlines())
    assert lines <= THIN_COMMAND_LINES, f'{path.name}: {lines} lines'


def exported(tree: ast.Module) -> Optional[list[str]]:
    """Return a module's ``__all__`` (None when it has none)."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            getattr(t, 'id', None) == '__all__' for t in node.targets
        ):
            return list(ast.literal_eval(node.value))
    return None


@pytest.mark.parametrize(
    'path',
    [p for p in MODULES if p.name != '__init__.py'],
    ids=lambda p: str(p.relative_to(PACKAGE)),
)
def test_a_layer_module_names_its_public_functions_and_classes_in_all(path):
    tree = ast.parse(path.read_text(encoding='utf-8'))
    defined = {
        node.name
        for node in tree.body
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith('_')
    }
    names = exported(tree)
    if names is None:
        assert not defined, f'{path.relative_to(PACKAGE)} has no __all__'
        return
    top = {
        t.id
        for n in tree.body
        if isinstance(n, ast.Assign)
        for t in n.targets
        if isinstance(t, ast.Name)
    }
    top |= {
        n.target.id
        for n in tree.body
        if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
    }
    imported = {
        (a.asname or a.name) for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names
    }
    assert defined <= set(names), f'not in __all__: {sorted(defined - set(names))}'
    assert set(names) <= defined | top | imported, (
        f'unknown: {sorted(set(names) - defined - top - imported)}'
    )


# an ImportError on purpose: what an import of the unbuilt compiled core raises (and the commands
# turn into one line naming the build command)
NOT_DESK_ERRORS = {'NotBuiltError'}


def test_every_error_the_package_raises_is_a_desk_error():
    bases = {}
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.ClassDef) and node.name.endswith('Error'):
                bases[node.name] = [getattr(b, 'id', getattr(b, 'attr', '')) for b in node.bases]
    desk = {'DeskError'}
    while grown := {name for name, b in bases.items() if desk & set(b)} - desk:
        desk |= grown
    assert set(bases) - desk == NOT_DESK_ERRORS
