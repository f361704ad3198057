"""Stand-in for python-soxr, which Debian 12 does not package.

librosa >= 0.10 does `import soxr` when it is imported (librosa/core/audio.py), although only
librosa.resample / librosa.load with a target rate ever call it. The fixture scripts
(tools/make_audio_fixtures.py, tools/eval_reference.py) never resample through librosa, so this
module only has to exist; any call fails loudly instead of resampling differently.
"""


def resample(*args, **kwargs):
    raise RuntimeError("soxr is not installed (tools/librosa_stubs/soxr.py is a stub): "
                       "the fixture scripts must not resample through librosa")

