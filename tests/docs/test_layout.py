"""The layout docs/development.md shows is the tree: every file it names exists, and every
module of the packages and every script is named in it."""

from pathlib import Path
import re
import subprocess

ROOT = Path(__file__).resolve().parents[2]
NAMED = re.compile(r'[\w./-]*\w\.(?:py|yaml|json|md|msg|xml|sh|mjs|urdf|png|txt)\b')


def layout_block() -> str:
    text = (ROOT / 'docs' / 'development.md').read_text(encoding='utf-8')
    section = text.split('## Layout', 1)[1]
    return section.split('```', 2)[1]


def tracked() -> list[str]:
    return subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.split()


def test_every_file_the_layout_names_exists():
    files = tracked()
    missing = [name for name in NAMED.findall(layout_block())
               if not name.startswith('out/')          # what a run writes
               and not any(f == name or f.endswith('/' + name) for f in files)]
    assert not missing, f'docs/development.md names files that are not in the tree: {missing}'


def test_every_module_and_script_is_in_the_layout():
    block = layout_block()
    named = set(NAMED.findall(block))
    basenames = {Path(name).name for name in named}
    unlisted = []
    for path in tracked():
        parts = Path(path).parts
        in_package = (len(parts) >= 5 and parts[:2] == ('ros2_ws', 'src')
                      and parts[3] == parts[2] and path.endswith('.py')
                      and not path.endswith('__init__.py'))
        script = len(parts) == 2 and parts[0] == 'scripts'
        if (in_package or script) and Path(path).name not in basenames:
            unlisted.append(path)
    assert not unlisted, f'docs/development.md does not show: {unlisted}'


def _imports() -> dict[str, set[str]]:
    """Return each module of the two Python packages with the package modules it imports
    (anywhere in it: a function's import counts as the module's)."""
    import ast

    roots = [ROOT / 'ros2_ws' / 'src' / name for name in ('dualarm_control', 'dualarm_sim')]
    files = {}
    for root in roots:
        for path in (root / root.name).rglob('*.py'):
            name = '.'.join(path.relative_to(root).with_suffix('').parts)
            files[name.removesuffix('.__init__')] = path
    graph = {}
    for name, path in files.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.ImportFrom) and node.module:
                found |= {m for m in [node.module] + [f'{node.module}.{a.name}'
                                                       for a in node.names] if m in files}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name in files}
        graph[name] = found - {name}
    return graph


def test_no_module_imports_itself_through_others():
    """No import cycle between the packages' modules (a function's import included)."""
    graph = _imports()
    state: dict[str, int] = {}          # 1: on the path, 2: done
    cycles = []

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        for other in sorted(graph[name]):
            if state.get(other) == 1:
                cycles.append(path[path.index(other):] + [other])
            elif other not in state:
                visit(other, path + [other])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles, f'import cycles: {cycles}'


ROS_SIDE = ('rclpy', 'mcap', 'mcap_ros2', 'rosidl_runtime_py', 'foxglove', 'builtin_interfaces',
            'diagnostic_msgs', 'geometry_msgs', 'rcl_interfaces', 'rosgraph_msgs',
            'sensor_msgs', 'std_msgs', 'std_srvs', 'dualarm_msgs')
LAYERS = ('nodes', 'transport', 'bringup')      # dualarm_control's packages above its core


def _external_imports(path: Path) -> set[str]:
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def test_the_core_imports_no_ros_and_no_layer_above_it():
    """dualarm_control's core (the model, the laws, estimation, distribution, the exchange
    protocol, the parameter specs) imports no rclpy, mcap or ROS message, and neither of
    nodes/, transport/; no module of dualarm_control imports dualarm_sim (the simulated
    cell, its twin and its bringup sit above the control package, never below it)."""
    package = ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'dualarm_control'
    wrong = []
    for path in package.rglob('*.py'):
        layer = path.relative_to(package).parts[0]
        imports = _external_imports(path)
        wrong += [(str(path.relative_to(package)), name) for name in imports
                  if name.split('.')[0] == 'dualarm_sim']
        if layer not in LAYERS:
            wrong += [(str(path.relative_to(package)), name) for name in imports
                      if name.split('.')[0] in ROS_SIDE
                      or any(name.startswith(f'dualarm_control.{up}') for up in LAYERS)]
    assert not wrong, f'imports across the layers: {wrong}'
