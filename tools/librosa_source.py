"""Runs the real librosa from a source checkout (librosa is not pip-installed here).

The fixture scripts (tools/make_audio_fixtures.py, tools/eval_reference.py) compute their goldens
with librosa's own code, never with a re-implementation: a bug written twice passes twice. A
"librosa source" is a folder holding the `librosa/` package of one tagged release, e.g.

    git -C /work/.mirror/librosa+librosa/repo archive 0.10.2.post1 librosa | tar -x -C DIR

`resolve()` makes that folder from the mirror when none is given, and `verify()` compares every
file of the given folder's `librosa/` with the tag in the mirror (git blob hashes), so a golden
is known to come from unmodified upstream code. `import_librosa()` imports it with the stubs of
tools/librosa_stubs/ on sys.path (soxr and resampy: not packaged by Debian 12, imported by
librosa at import time, never called because nothing here resamples through librosa).

One interpreter holds one librosa: import each version in a fresh process.
"""
import atexit
import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

TOOLS = pathlib.Path(__file__).resolve().parent
STUBS = TOOLS / "librosa_stubs"
MIRROR = pathlib.Path("/work/.mirror/librosa+librosa/repo")
TAGS = {  # tag -> commit (git rev-parse TAG^{commit} in the mirror)
    "0.8.0": "f76aeee5d018fc36d3aa3e4d4e9ad7851755cefb",
    "0.10.1": "09e4a622456bbad314e2e6d5c75879f56d728b9b",
    "0.10.2.post1": "c295e2ada7c307bc55765b1fc72ef5c1cb7cbbac",
}


def _git(*args, **kwargs):
    return subprocess.run(["git", "-C", str(MIRROR), *args], check=True, capture_output=True, **kwargs)


def extract(tag, dest):
    """`git archive` of librosa/ at the tag's commit into dest; returns dest."""
    dest = pathlib.Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    archive = _git("archive", "--format=tar", TAGS[tag], "librosa").stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


def verify(src, tag):
    """Every file of librosa/ at the tag equals src/librosa/... (and src has no extra .py files)."""
    src = pathlib.Path(src)
    commit = TAGS[tag]
    if not MIRROR.exists():
        return f"librosa {tag}: mirror {MIRROR} absent, {src} not compared with the tag"
    listing = _git("ls-tree", "-r", commit, "librosa", text=True).stdout.splitlines()
    tracked, bad = set(), []
    for line in listing:
        meta, path = line.split("\t", 1)
        _, kind, sha = meta.split()
        if kind != "blob":
            continue
        tracked.add(path)
        local = src / path
        if not local.is_file():
            bad.append(f"missing {path}")
            continue
        data = local.read_bytes()
        if hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest() != sha:
            bad.append(f"differs {path}")
    for extra in sorted((src / "librosa").rglob("*.py")):
        rel = extra.relative_to(src).as_posix()
        if rel not in tracked:
            bad.append(f"extra {rel}")
    if bad:
        raise SystemExit(f"{src} is not librosa {tag} ({commit[:8]}): " + ", ".join(bad[:10]))
    return f"librosa {tag}: all {len(tracked)} files of librosa/ equal tag {tag} ({commit[:8]})"


def resolve(src, tag, scratch):
    """(folder holding librosa/, provenance line). src None: extracted from the mirror."""
    if src is None:
        if not MIRROR.exists():
            raise SystemExit(f"no librosa {tag} source given and no mirror at {MIRROR}")
        src = extract(tag, pathlib.Path(scratch) / f"librosa-{tag}")
    return pathlib.Path(src), verify(src, tag)


def import_librosa(src, tag):
    """Imports librosa from src (in a process that has not imported librosa) and returns it."""
    if any(name == "librosa" or name.startswith("librosa.") for name in sys.modules):
        raise RuntimeError("librosa is already imported in this interpreter")
    src = pathlib.Path(src).resolve()
    sys.dont_write_bytecode = True  # leave the source folder as it was
    cache = tempfile.mkdtemp(prefix="librosa-numba-")  # numba's cache=True would write there too
    atexit.register(shutil.rmtree, cache, True)
    os.environ["NUMBA_CACHE_DIR"] = cache
    import numpy as np
    if tag == "0.8.0":
        # 0.8.0 uses np.complex, np.float, ... which numpy 1.24 removed; they were the builtins.
        for name, value in dict(complex=complex, float=float, int=int, bool=bool, object=object).items():
            if name not in np.__dict__:
                setattr(np, name, value)
    sys.path[:0] = [str(src), str(STUBS)]
    import librosa
    where = pathlib.Path(librosa.__file__).resolve()
    if src not in where.parents or librosa.__version__ != tag:
        raise RuntimeError(f"imported librosa {librosa.__version__} from {where}, wanted {tag} from {src}")
    return librosa
