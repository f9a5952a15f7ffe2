"""The layering of docs/architecture.md, enforced: each package imports only the ones below it.

Two checks: every ``import`` of every module of ``kin_ros`` (read with ``ast``, at any depth, so
lazy imports inside functions count too) stays inside the edges of ``ALLOWED``; and the packages
that must work without ROS import, every module of them, with rclpy and the message packages
blocked (their module-level code never reaches for rclpy).
"""

import ast
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest

ROOT = Path(__file__).resolve().parents[2] / 'kin_ros'

#: Top-level helper modules with no kin_ros imports of their own, usable from anywhere.
HELPERS = {'arguments', 'paths', 'dds_env', 'process_group', 'realtime', 'units'}

#: What each part of kin_ros may import (besides itself and HELPERS): the arrows of
#: docs/architecture.md. Tools (nodes, commands, cli, demo) stand on the libraries; ``ros``
#: adapts ``tree`` (the transform buffer), ``models`` and ``live`` (the bridge) to rclpy over
#: ``interfaces``; ``bag`` and ``live`` never reach ``ros``; nothing reaches a tool.
ALLOWED = {
    'geometry': set(),
    'tree': {'geometry'},
    'models': {'geometry'},
    'interfaces': {'geometry'},
    'bag': {'geometry', 'tree', 'interfaces'},
    'live': {'geometry', 'tree', 'interfaces'},
    'ros': {'geometry', 'tree', 'models', 'interfaces', 'live'},
    'demo': {'geometry', 'tree', 'models', 'interfaces', 'bag', 'live', 'ros'},
    'nodes': {'geometry', 'tree', 'models', 'interfaces', 'bag', 'live', 'ros', 'demo'},
    'commands': {'geometry', 'tree', 'models', 'interfaces', 'ros'},
    # cli: `kin_ros bag record|play` run mcap_record's and mcap_replay's nodes.
    'cli': {'geometry', 'tree', 'models', 'interfaces', 'bag', 'ros', 'commands', 'nodes'},
    '': set(),   # kin_ros/__init__.py
}
for _helper in HELPERS:
    ALLOWED[_helper] = set()

#: Modules that only re-export a module moved up the table, under its old name, for an importer
#: not yet moved (module -> the one module it may import against the arrows).
RE_EXPORTS = {'kin_ros.ros.runtime': 'kin_ros.nodes.runtime'}

#: Packages that import, every module, with rclpy and the message packages blocked.
WITHOUT_ROS = ['geometry', 'tree', 'models', 'interfaces', 'bag', 'live']
#: Of those, the ones no import of rclpy reaches at all, not even a lazy one in a function.
NEVER_RCLPY = ['geometry', 'tree', 'models', 'live']
BLOCKED = ('rclpy', 'geometry_msgs', 'nav_msgs', 'std_msgs', 'builtin_interfaces', 'tf2_msgs',
           'sensor_msgs', 'rosgraph_msgs')


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(ROOT.rglob('*.py')):
        parts = path.relative_to(ROOT.parent).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out.append(('.'.join(parts), path))
    return out


def _part(module: str) -> str:
    """Return the layer of ``kin_ros.x.y`` (``x``), '' for the package itself."""
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else ''


def _imports(module: str, path: Path, top_level_only: bool = False) -> list[tuple[int, str]]:
    """Return ``(line, imported module)`` of every import in a file (absolute names)."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    nodes = tree.body if top_level_only else ast.walk(tree)
    if top_level_only:   # module level, including inside if/try blocks at module level
        nodes = [n for stmt in tree.body for n in ast.walk(stmt)
                 if not isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
    package = module if path.name == '__init__.py' else module.rpartition('.')[0]
    out = []
    for node in nodes:
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                name = '.'.join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ''
            out.append((node.lineno, name))
    return out


def test_every_part_of_kin_ros_is_in_the_table():
    parts = {_part(m) for m, _ in _modules()}
    assert parts <= set(ALLOWED), f'classify these in ALLOWED: {sorted(parts - set(ALLOWED))}'
    assert set(WITHOUT_ROS) <= parts and set(NEVER_RCLPY) <= set(WITHOUT_ROS)


def test_imports_follow_the_arrows():
    wrong = []
    for module, path in _modules():
        own = _part(module)
        for line, name in _imports(module, path):
            if name != 'kin_ros' and not name.startswith('kin_ros.'):
                continue
            target = _part(name)
            if target in (own, *HELPERS) or target in ALLOWED[own]:
                continue
            if RE_EXPORTS.get(module) == name:
                continue
            wrong.append(f'{path.relative_to(ROOT.parent)}:{line}: {own or "kin_ros"} -> '
                         f'{name}')
    assert not wrong, 'imports against docs/architecture.md:\n' + '\n'.join(wrong)


def test_the_checker_sees_a_wrong_arrow(tmp_path):
    # The walk above would pass vacuously if it found no imports: a bag module importing ros,
    # relatively and lazily, is seen.
    path = tmp_path / 'offline.py'
    path.write_text('def f():\n    from ..ros import conversions\n    import rclpy\n')
    names = [n for _, n in _imports('kin_ros.bag.offline', path)]
    assert names == ['kin_ros.ros', 'rclpy']
    assert _part(names[0]) not in ALLOWED['bag']
    assert _imports('kin_ros.bag.offline', path, top_level_only=True) == []


@pytest.mark.parametrize('part', WITHOUT_ROS)
def test_no_rclpy_at_module_level(part):
    found = [f'{path.relative_to(ROOT.parent)}:{line}: {name}'
             for module, path in _modules() if _part(module) == part
             for line, name in _imports(module, path, top_level_only=True)
             if name.split('.')[0] in BLOCKED]
    assert not found, found


@pytest.mark.parametrize('part', NEVER_RCLPY)
def test_pure_parts_never_import_rclpy(part):
    found = [f'{path.relative_to(ROOT.parent)}:{line}: {name}'
             for module, path in _modules() if _part(module) == part
             for line, name in _imports(module, path)
             if name.split('.')[0] in BLOCKED]
    assert not found, found


def test_libraries_import_with_ros_blocked():
    modules = [m for m, _ in _modules() if _part(m) in WITHOUT_ROS]
    code = textwrap.dedent(f"""
        import sys
        for name in {BLOCKED!r}:
            sys.modules[name] = None
        import importlib
        for mod in {modules!r}:
            importlib.import_module(mod)
        ros = sorted(m for m in sys.modules if m.startswith(('rclpy', 'rosidl_runtime', '_msgs'))
                     and sys.modules[m] is not None)
        assert not ros, ros
        print('ok', len({modules!r}))
    """)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f'ok {len(modules)}'
    assert len(modules) > 40


def test_this_session_blocks_rclpy_when_asked():
    import os
    if os.environ.get('KIN_ROS_BLOCK_RCLPY') != '1':
        pytest.skip('core session started without KIN_ROS_BLOCK_RCLPY=1')
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return
    raise AssertionError('rclpy imported although the core session blocks it')
