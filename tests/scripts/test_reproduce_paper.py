"""scripts/reproduce_paper.py writes its figures and summary.json."""

import json
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[2]


def test_reproduce_paper_writes_figures_and_summary(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'reproduce_paper.py'),
                             '--out', str(tmp_path)], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    for name in ('fig8.png', 'fig10.png', 'fig11.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    figures = json.loads((tmp_path / 'summary.json').read_text())
    for key in ('joint6_torque_max_before_Nm', 'joint6_torque_max_after_Nm',
                'torque_over_limit_max_before', 'torque_over_limit_max_after',
                'position_error_max_before_m', 'position_error_max_after_m', 'delta_m',
                'compensation_active_s'):
        assert isinstance(figures[key], float)
    assert figures['delta_m'] == 0.004 * 0.0254
    assert figures['joint6_saturates_as_printed'] is False
    assert figures['scaled_limit']['compensation_active_s'] > 0
