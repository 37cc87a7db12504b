"""Tier 4: flake8 over the package, tests, bench and launch files (ament settings in setup.cfg)."""

from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]


def test_flake8_clean():
    names = ('ved_bridge_sim', 'test', 'bench', 'launch', 'setup.py')
    targets = [str(ROOT / name) for name in names if (ROOT / name).exists()]
    result = subprocess.run([sys.executable, '-m', 'flake8', *targets], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
