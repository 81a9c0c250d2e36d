"""
The package's layout holds: a ROS-free core, nodes that never import each other, no import cycle.

Read from the code itself: the import statements (module level and inside functions) of every
module, and the modules imported in a fresh interpreter where ROS cannot be imported.
"""

import ast
import io
from pathlib import Path
import re
import subprocess
import sys
import tokenize

from humanoid_vs_ros.robot.profiles import available_profiles
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'humanoid_vs_ros'
#: Sub-packages (and modules) that must work without ROS.
ROS_FREE = ('core', 'robot', 'vision', 'walking', 'sim', 'analysis', 'bags', 'testing',
            'config', 'errors', 'faults', 'lockstep/schedule', 'tools/experiment/spec',
            'tools/sweep/spec', 'tools/sweep/report')
ROS_FREE_TESTS = ('core', 'vision', 'walking', 'sim', 'analysis')


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


def _imports() -> dict[str, set[str]]:
    """Return {module: package modules it imports} for every module of the package."""
    modules = {_module_name(p): p for p in PACKAGE.rglob('*.py')}
    out = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                subs = [f'{node.module}.{a.name}' for a in node.names]
                # "from package import submodule" needs the submodule, not the package's body
                targets = [s for s in subs if s in modules]
                if len(targets) < len(subs):
                    targets.append(node.module)
            found.update(t for t in targets if t in modules and t != name)
        out[name] = found
    return out


def _ros_free_modules() -> list[str]:
    names = []
    for entry in ROS_FREE:
        path = PACKAGE / entry
        files = sorted(path.rglob('*.py')) if path.is_dir() else [path.with_suffix('.py')]
        names += [_module_name(p) for p in files if p.name != '__main__.py']
    return names


def test_the_ros_free_packages_import_where_ros_is_absent():
    code = ('import sys; sys.path.insert(0, "test"); import no_ros, importlib\n'
            f'for m in {_ros_free_modules()!r}:\n    importlib.import_module(m)\n')
    run = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]


def test_the_ros_free_tests_are_collected_where_ros_is_absent():
    code = ('import sys; sys.path.insert(0, "test"); import no_ros, pytest\n'
            f'sys.exit(pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider", '
            f'*{[f"test/{d}" for d in ROS_FREE_TESTS]!r}]))\n')
    run = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:]
    assert ' tests collected' in run.stdout or 'tests collected' in run.stdout


def test_nodes_never_import_nodes_and_the_core_never_imports_ros():
    imports = _imports()
    ros_free = set(_ros_free_modules())
    for name, deps in imports.items():
        if name.startswith('humanoid_vs_ros.nodes.'):
            assert not {d for d in deps if d.startswith('humanoid_vs_ros.nodes')}, name
        if any(name == f'humanoid_vs_ros.{e.replace("/", ".")}' or
               name.startswith(f'humanoid_vs_ros.{e.replace("/", ".")}.') for e in ROS_FREE):
            bad = {d for d in deps if d.startswith(('humanoid_vs_ros.ros', 'humanoid_vs_ros.nodes',
                                                    'humanoid_vs_ros.tools.'))
                   and d not in ros_free}
            assert not bad, (name, bad)


#: Sub-packages that know no robot: they take a robot profile (``robot/profiles.py``).
ROBOT_FREE = ('core', 'nodes', 'walking')
#: Every robot there is a profile of (``config/robots``), by name.
_ROBOT_NAME = re.compile('|'.join(available_profiles()), re.IGNORECASE)


def _robot_names(source: str) -> list[tuple[int, str]]:
    """Return (line, token) of every identifier, string or comment of ``source`` naming a robot."""
    kinds = {tokenize.NAME, tokenize.STRING, tokenize.COMMENT}
    kinds |= {getattr(tokenize, 'FSTRING_MIDDLE', tokenize.STRING)}
    return [(t.start[0], t.string)
            for t in tokenize.generate_tokens(io.StringIO(source).readline)
            if t.type in kinds and _ROBOT_NAME.search(t.string)]


def test_the_scan_finds_a_robot_name_wherever_it_hides():
    hits = _robot_names('from x import nao\ny = "the NAO"  # Nao\nclass NaoSim:\n    pass\n'
                        'z = load("op3")  # the OP3\n')
    assert [line for line, _ in hits] == [1, 2, 2, 3, 5, 5]
    assert {'nao', 'op3'} <= set(available_profiles())
    assert _robot_names('robot = "a walking humanoid"  # its profile\n') == []


def test_core_nodes_and_walking_name_no_robot():
    """The core, the nodes and the walking generator read a profile; none names a robot."""
    found = []
    for entry in ROBOT_FREE:
        for path in sorted((PACKAGE / entry).rglob('*.py')):
            found += [f'{path.relative_to(ROOT)}:{line}: {tok[:60]}'
                      for line, tok in _robot_names(path.read_text(encoding='utf-8'))]
    assert not found, '\n'.join(found)


def test_only_the_benchmarks_import_the_test_apparatus():
    """``testing`` serves the tests and ``hvs-bench``: no production module imports it."""
    for name, deps in _imports().items():
        if not name.startswith(('humanoid_vs_ros.testing', 'humanoid_vs_ros.tools.bench')):
            assert not {d for d in deps if d.startswith('humanoid_vs_ros.testing')}, name


def test_there_is_no_import_cycle():
    imports = _imports()
    # a package's __init__ is imported with each of its modules: count only real modules
    graph = {m: {d for d in deps if imports.get(d) is not None} for m, deps in imports.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                pytest.fail('import cycle: ' + ' -> '.join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_package_xml_declares_every_ros_package_the_code_imports():
    declared = set(re.findall(r'<exec_depend>([\w-]+)</exec_depend>',
                              (ROOT / 'package.xml').read_text(encoding='utf-8')))
    used = set()
    for path in PACKAGE.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            used.update(n.split('.')[0] for n in names)
    ros = {n for n in used if n in ('rclpy', 'ament_index_python')
           or n.endswith(('_msgs', '_interfaces'))}
    assert ros and ros <= declared, sorted(ros - declared)


def test_test_modules_have_unique_basenames():
    """The rooms have no __init__.py: pytest imports each test module by its basename."""
    seen: dict[str, Path] = {}
    clashes = []
    for path in sorted((ROOT / 'test').rglob('test_*.py')):
        if path.name in seen:
            clashes.append(f'{seen[path.name].relative_to(ROOT)} and {path.relative_to(ROOT)}')
        seen.setdefault(path.name, path)
    assert not clashes, f'test modules with the same basename: {clashes}'
