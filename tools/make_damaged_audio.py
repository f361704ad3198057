#!/usr/bin/env python3
"""Writes tests/data/audio/damaged/: small audio files cut short or written by a streaming tool.

    /usr/bin/python3 tools/make_damaged_audio.py      # Debian python3-soundfile, python3-numpy

  cut_at_frame.flac -- a 1 s FLAC cut at a frame boundary after about half: libsndfile decodes
                       the first half without an error; STREAMINFO still declares 1 s.
  cut.wav           -- a 1 s 16-bit WAV with its second half missing (the data chunk's length
                       says 1 s).
  streamed.wav      -- a complete 1 s WAV whose RIFF and data lengths are 0xFFFFFFFF, as ffmpeg
                       or sox write to a pipe: not damaged, must load whole.
"""
import io
import pathlib
import re

import numpy as np
import soundfile as sf

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "audio" / "damaged"
RATE = 16000


def encoded(fmt, subtype):
    t = np.arange(RATE) / RATE
    x = 0.3 * np.sin(2 * np.pi * 220 * t) * (1 + 0.5 * np.sin(2 * np.pi * 3 * t))
    buf = io.BytesIO()
    sf.write(buf, x, RATE, format=fmt, subtype=subtype)
    return bytearray(buf.getvalue())


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    flac = encoded("FLAC", "PCM_16")
    frames = [m.start() for m in re.finditer(b"\xff\xf8", flac)]
    (OUT / "cut_at_frame.flac").write_bytes(flac[:frames[len(frames) // 2]])
    wav = encoded("WAV", "PCM_16")
    (OUT / "cut.wav").write_bytes(wav[:44 + RATE])  # header + half of the 2-byte samples
    data = wav.find(b"data")
    wav[4:8] = wav[data + 4:data + 8] = b"\xff\xff\xff\xff"
    (OUT / "streamed.wav").write_bytes(wav)


if __name__ == "__main__":
    main()
