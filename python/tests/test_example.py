"""examples/generate.py, run as a user runs it: the BVH it writes equals `casg generate`'s."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR, run_casg

EXAMPLE = SOURCE_DIR / "examples" / "generate.py"


def run_example(*args):
    return subprocess.run([sys.executable, EXAMPLE, *map(str, args)], capture_output=True, text=True,
                          env=dict(os.environ))


def test_example_writes_the_clis_motion(model_dir, speech, tmp_path):
    assert len(EXAMPLE.read_text().splitlines()) < 40
    out = tmp_path / "example.bvh"
    r = run_example(model_dir, speech[0], out, "--device", "cpu")
    assert r.returncode == 0, r.stderr
    assert "120 frames" in r.stdout
    cli = tmp_path / "cli.bvh"
    assert run_casg("generate", "--model", model_dir, "--audio", speech[0], "--out", cli, "--device", "cpu").returncode == 0
    assert out.read_text() == cli.read_text()


def test_example_reports_errors(model_dir, tmp_path):
    r = run_example(model_dir, tmp_path / "missing.wav", tmp_path / "x.bvh")
    # One line (after the Vulkan device's own line on stderr) naming the file.
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode != 0 and last.startswith("generate.py: ") and "missing.wav" in last
    assert not (tmp_path / "x.bvh").exists()
