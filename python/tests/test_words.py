"""casg.load_words, casg.parse_words and casg.write_textgrid: TTS engines' word events in, a TextGrid
out that reads back to the same words."""
import pytest

import casg
from conftest import TEST_DATA

TRANSCRIPTS = TEST_DATA / "transcripts"


def test_load_words_reads_tts_events():
    assert casg.load_words(TRANSCRIPTS / "edge_tts_boundaries.json") == [("Hello", 0.1, 0.425),
                                                                         ("World", 0.45, 0.8375)]
    marks = casg.load_words(TRANSCRIPTS / "polly_marks.jsonl")
    assert [w for w, _, _ in marks] == ["Mary", "had", "a", "little", "lamb"]
    assert marks[-1][2] == pytest.approx(1.1)
    assert casg.load_words(TRANSCRIPTS / "plain.txt")[0][1] == -1.0  # untimed


def test_parse_words_takes_json_text_and_names_the_field():
    text = (TRANSCRIPTS / "elevenlabs_alignment.json").read_text()
    assert casg.parse_words(text) == [("Hi", 0.0, 0.163), ("there.", 0.197, 0.662)]
    with pytest.raises(casg.Error, match=r"parse_words: timepoints\[0\]: needs a number"):
        casg.parse_words('{"timepoints": [{"markName": "a"}]}')
    with pytest.raises(FileNotFoundError):
        casg.load_words(TRANSCRIPTS / "missing.json")


def test_write_textgrid_reads_back_exactly(tmp_path):
    words = [("Hello", 0.1, 1.0 / 3), ("world", 0.5, 0.9)]
    out = tmp_path / "take.TextGrid"
    casg.write_textgrid(out, words, 1.5)
    assert casg.load_words(out) == words
    with pytest.raises(casg.Error, match="beyond the audio"):
        casg.write_textgrid(tmp_path / "late.TextGrid", [("late", 1.0, 2.0)], 1.5)
    assert not (tmp_path / "late.TextGrid").exists()
