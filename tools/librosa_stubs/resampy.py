"""Stand-in for resampy, which Debian 12 does not package.

librosa 0.8.0 does `import resampy` when it is imported and reads two filter roll-offs at import
time (librosa/core/audio.py: BW_BEST / BW_FASTEST = resampy.filters.get_filter(...)[2]); librosa
0.10.x imports it lazily for res_type='kaiser_*'. The fixture scripts never resample through
librosa, so only those two numbers have to be there (resampy's own values for kaiser_best and
kaiser_fast); resampling itself fails loudly.
"""
import types

_ROLLOFF = {"kaiser_best": 0.9475937167399596, "kaiser_fast": 0.85}


def _get_filter(name):
    return None, None, _ROLLOFF[name]


filters = types.SimpleNamespace(get_filter=_get_filter)


def resample(*args, **kwargs):
    raise RuntimeError("resampy is not installed (tools/librosa_stubs/resampy.py is a stub): "
                       "the fixture scripts must not resample through librosa")
