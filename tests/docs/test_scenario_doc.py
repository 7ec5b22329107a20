"""The scenarios' documentation and files agree with the parameters the nodes declare.

rclpy drops a parameter that a node does not declare without a word, so a misspelled key
in a scenario would silently do nothing: every key of every scenario must be declared.
"""

from pathlib import Path
import subprocess
import sys

import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / 'scripts'))

import scenario_keys  # noqa: E402  (a script of this repository)


def test_the_key_tables_are_generated_from_the_specs():
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'scenario_keys.py'),
                             '--check'], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_every_key_of_every_scenario_is_declared_by_its_node():
    """A node's section holds its own keys; the cell's ``/**`` section keys some node takes."""
    declared = {node: {spec.name for spec in specs} for node, specs in scenario_keys.NODES}
    scenarios = sorted((ROOT / 'ros2_ws' / 'src' / 'dualarm_control' / 'scenarios')
                       .glob('*.yaml'))
    assert len(scenarios) >= 5
    for path in scenarios:
        content = yaml.safe_load(path.read_text())
        for key, section in content.items():
            if key == '/**':                  # the cell's section: every node takes it
                every = set().union(*declared.values())
                unknown = set(section['ros__parameters']) - every
                assert not unknown, f'{path.name}: no node declares {sorted(unknown)}'
                continue
            assert key.startswith('/**/'), f'{path.name}: {key!r} reaches the root only'
            node = key.removeprefix('/**/')
            assert node in declared, f'{path.name}: unknown node {node!r}'
            unknown = set(section['ros__parameters']) - declared[node]
            assert not unknown, f'{path.name}: {node} declares no {sorted(unknown)}'
