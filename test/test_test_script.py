"""scripts/test.sh: each concurrent run on one machine gets its own block of ROS domains."""
import fcntl
import os
import subprocess

import pytest

from graph_harness import ROOT

BLOCKS = [10 * b + 10 for b in range(22)]


def run_test_script(tmp_path):
    """test.sh collecting one small test file, with its lock files in ``tmp_path``; returns its output."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    env['TMPDIR'] = str(tmp_path)
    result = subprocess.run([str(ROOT / 'scripts' / 'test.sh'), '--co', '-q', 'test/test_metrics.py'], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout + result.stderr


@pytest.mark.parametrize('free', [[90], [220], []])
def test_a_run_takes_a_domain_block_no_other_run_holds(tmp_path, free):
    held = []
    for base in BLOCKS:
        if base not in free:
            f = open(tmp_path / f'hexapod_hormone_domains_{base}.lock', 'a')
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)     # as another run's test.sh holds it
            held.append(f)
    try:
        out = run_test_script(tmp_path)
    finally:
        for f in held:
            f.close()
    if free:
        assert f'ROS_DOMAIN_ID={free[0]} ' in out
    else:
        assert 'every domain block is held by another test run: sharing one' in out
        assert any(f'ROS_DOMAIN_ID={base} ' in out for base in BLOCKS)
