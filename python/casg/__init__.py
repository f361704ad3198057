"""casg: co-speech gesture generation (speech audio in, BVH motion out). docs/PYTHON.md."""
from ._casg import (CASG_MEL, Error, Model, Motion, __version__, evaluate, frechet_distance, gahr,
                    load_audio, load_words, mel, motion_stats, parse_words, read_bvh, write_bvh,
                    write_textgrid)

__all__ = ["CASG_MEL", "Error", "Model", "Motion", "__version__", "evaluate", "frechet_distance", "gahr",
           "load_audio", "load_words", "mel", "motion_stats", "parse_words", "read_bvh", "write_bvh",
           "write_textgrid"]
