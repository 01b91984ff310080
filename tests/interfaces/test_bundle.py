"""interfaces.bundle: a step's frames for one receiver in one publication, and what a receiver refuses."""
import pytest
from hypothesis import given, strategies as st

from interfaces import bundle, codec
from interfaces.messages import ClockGrantMsg

TOPIC = st.text(st.characters(blacklist_categories=("Cs",)), max_size=40)


@given(st.lists(st.tuples(TOPIC, st.binary(max_size=300)), max_size=20))
def test_unpack_gives_back_every_section_in_order(sections):
    assert bundle.unpack(bundle.pack(sections)) == sections


def test_a_bundle_is_a_json_header_line_then_the_frames_unchanged():
    grant = codec.encode(ClockGrantMsg(t_ns=5, step=0, epoch_ns=5, end_ns=9, published={}, participants=["flight", "ground"]), 0, 5)
    frame = codec.join_frame([grant, grant])  # a frame keeps its own newlines
    b = bundle.pack([("epg/sim/clock", grant), ("epg/sim/x", frame)])
    head, _, rest = b.partition(b"\n")
    assert head == b'[["epg/sim/clock",%d],["epg/sim/x",%d]]' % (len(grant), len(frame))
    assert rest == grant + frame


@pytest.mark.parametrize("junk, why", [
    (b"", "no header"), (b"no newline at all", "no header"), (b"{}\n", "bad header"),
    (b'[["a",1,2]]\n', "bad header"), (b'[["a","1"]]\nx', "bad header"), (b'[[1,1]]\nx', "bad header"),
    (b'[["a",-1]]\n', "-1 bytes"), (b'[["a",5]]\nabc', "add up"), (b'[["a",1]]\nabc', "add up"),
    (b"\xff\xfe\n", "bad header"),
])
def test_a_malformed_bundle_is_refused_whole_with_the_reason(junk, why):
    with pytest.raises(bundle.BundleError, match=why):
        bundle.unpack(junk)


def test_bounds_refuse_a_bundle_too_large_or_with_too_many_sections(monkeypatch):
    monkeypatch.setattr(bundle, "MAX_BUNDLE_BYTES", 100)
    with pytest.raises(bundle.BundleError, match="more than 100"):
        bundle.unpack(bundle.pack([("t", b"x" * 200)]))
    monkeypatch.setattr(bundle, "MAX_SECTIONS", 3)
    with pytest.raises(bundle.BundleError, match="4 sections"):
        bundle.unpack(bundle.pack([("t", b"")] * 4))



def test_a_topic_too_long_refuses_the_bundle_whole():  # (it would go whole into a stderr line and the log)
    with pytest.raises(bundle.BundleError, match="a topic of 257 characters"):
        bundle.unpack(bundle.pack([("epg/flight/" + "x" * 246, b"")]))


def test_keys_name_sender_and_receiver():
    assert bundle.key("sim", "flight") == "epg/sim/to/flight"
    assert bundle.sender_of("epg/ground/to/recorder") == ("ground", "recorder")
    assert bundle.sender_of("epg/sim/clock") is None
