"""The SecOC room: AES-128 and CMAC against FIPS 197 and RFC 4493 (NIST SP 800-38B) vectors and `cryptography`;
the sender and receiver (C and `firmware_model.secoc`) against frames built here from the documented layout."""

from __future__ import annotations

import pytest
from cryptography.hazmat.primitives import cmac
from cryptography.hazmat.primitives.ciphers import algorithms
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model import secoc
from firmware_model.secoc import Verdict
from tests.secoc_c import Rx, SecocC, Tx

RFC_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
RFC_MESSAGE = bytes.fromhex(
    "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e5130c81c46a35ce411"
    "e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710"
)
KEY = bytes.fromhex("000102030405060708090a0b0c0d0e0f")
DATA_ID = 0x1100


@pytest.fixture(scope="module")
def c(secoc_c) -> SecocC:
    return secoc_c


def reference_frame(key: bytes, data_id: int, pdu: bytes, freshness: int, carried: int | None = None) -> bytes:
    """A secured frame built from the layout in firmware_model/secoc.py's docstring, with cryptography's CMAC."""
    body = pdu.ljust(8, b"\0")
    mac = cmac.CMAC(algorithms.AES(key))
    mac.update(data_id.to_bytes(2, "big") + body + freshness.to_bytes(4, "big"))
    low = freshness & 0xFFFF if carried is None else carried
    return body + low.to_bytes(2, "little") + mac.finalize()[:8] + b"\0\0"


@pytest.mark.parametrize(
    ("key", "plaintext", "ciphertext"),
    [  # FIPS 197 Appendix B and Appendix C.1
        ("2b7e151628aed2a6abf7158809cf4f3c", "3243f6a8885a308d313198a2e0370734", "3925841d02dc09fbdc118597196a0b32"),
        ("000102030405060708090a0b0c0d0e0f", "00112233445566778899aabbccddeeff", "69c4e0d86a7b0430d8cdb78070b4c55a"),
    ],
)
def test_aes128_matches_fips197_examples(c, key, plaintext, ciphertext):
    assert c.aes(bytes.fromhex(key), bytes.fromhex(plaintext)).hex() == ciphertext


def test_cmac_subkeys_match_rfc4493_section_4(c):
    k = c.key(RFC_KEY)
    assert bytes(k.k1).hex() == "fbeed618357133667c85e08f7236a8de"
    assert bytes(k.k2).hex() == "f7ddac306ae266ccf90bc11ee46d513b"


@pytest.mark.parametrize(
    ("length", "tag"),
    [  # RFC 4493 section 4, examples 1-4 (NIST SP 800-38B D.1)
        (0, "bb1d6929e95937287fa37d129b756746"),
        (16, "070a16b46b4d4144f79bdd9dd04a287c"),
        (40, "dfa66747de9ae63030ca32611497c827"),
        (64, "51f0bebf7e3b9d92fc49741779363cfe"),
    ],
)
def test_cmac_matches_rfc4493_examples(c, length, tag):
    assert c.cmac(c.key(RFC_KEY), RFC_MESSAGE[:length]).hex() == tag


@settings(max_examples=300, deadline=None)
@given(key=st.binary(min_size=16, max_size=16), message=st.binary(max_size=100))
def test_cmac_equals_cryptographys_on_random_keys_and_messages(c, key, message):
    reference = cmac.CMAC(algorithms.AES(key))
    reference.update(message)
    assert c.cmac(c.key(key), message) == reference.finalize()


@given(a=st.binary(min_size=8, max_size=8), flip=st.integers(0, 63))
def test_tag_comparison_tells_any_one_bit_apart(c, a, flip):
    b = bytearray(a)
    b[flip // 8] ^= 1 << (flip % 8)
    assert c.equal(a, a) and not c.equal(a, bytes(b))


def test_senders_write_the_documented_frame_from_freshness_one(c):
    sender, tx, key = secoc.Sender(KEY, DATA_ID), Tx(), c.key(KEY)
    for freshness in range(1, 4):
        pdu = bytes([freshness, 2, 3, 4, 5])
        expected = reference_frame(KEY, DATA_ID, pdu, freshness)
        assert sender.protect(pdu) == expected
        assert c.protect(tx, key, DATA_ID, pdu) == expected


def test_an_exhausted_freshness_value_sends_nothing(c):
    sender, tx = secoc.Sender(KEY, DATA_ID), Tx(secoc.FRESHNESS_MAX - 1)
    sender.freshness = secoc.FRESHNESS_MAX - 1
    assert sender.protect(b"\1") is not None and c.protect(tx, c.key(KEY), DATA_ID, b"\1") is not None
    assert sender.protect(b"\1") is None and c.protect(tx, c.key(KEY), DATA_ID, b"\1") is None


class Both:
    """The C and the Python receiver of one message, fed the same frames: their verdicts must agree."""

    def __init__(self, c: SecocC, key: bytes = KEY) -> None:
        self.c, self.key, self.rx, self.py = c, c.key(key), Rx(), secoc.Receiver(key, DATA_ID)

    def verify(self, frame: bytes) -> Verdict:
        verdict = self.c.verify(self.rx, self.key, DATA_ID, frame)
        assert verdict == self.py.verify(frame)
        assert (self.rx.freshness, self.rx.silent_steps) == (self.py.freshness, self.py.silent_steps)
        return Verdict(verdict)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.c.step(self.rx)
            self.py.step()


def test_receivers_accept_authentic_frames_and_refuse_their_replay(c):
    rx = Both(c)
    frames = [reference_frame(KEY, DATA_ID, bytes([i]), i) for i in range(1, 6)]
    assert [rx.verify(f) for f in frames] == [Verdict.AUTHENTIC] * 5
    assert rx.verify(frames[-1]) == Verdict.REPLAYED  # the same frame again
    assert rx.verify(frames[1]) == Verdict.REPLAYED  # an older one
    assert rx.verify(reference_frame(KEY, DATA_ID, b"\6", 6)) == Verdict.AUTHENTIC


def test_the_window_is_sixteen_ahead_plus_one_per_step_of_silence(c):
    rx = Both(c)
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", 16)) == Verdict.AUTHENTIC  # 15 lost, then one
    jump = reference_frame(KEY, DATA_ID, b"", 16 + 17)
    assert rx.verify(jump) == Verdict.OUT_OF_WINDOW
    rx.step()
    assert rx.verify(jump) == Verdict.AUTHENTIC  # one step later it may be one further
    rx.step(100)
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", 33 + 117)) == Verdict.OUT_OF_WINDOW
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", 33 + 116)) == Verdict.AUTHENTIC


def test_the_full_value_is_rebuilt_across_the_carried_bits_wrap(c):
    rx = Both(c)
    rx.py.freshness = rx.rx.freshness = 0xFFFF - 2
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", 0x10001)) == Verdict.AUTHENTIC  # carried 0x0001
    assert rx.py.freshness == 0x10001
    # the right low bits with the old high half's MAC: the MAC is over the full value
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", 0x00002, carried=0x0002)) == Verdict.MAC_FAILED


def test_the_value_after_the_last_is_out_of_the_window(c):
    rx = Both(c)
    rx.py.freshness = rx.rx.freshness = secoc.FRESHNESS_MAX - 3
    last = reference_frame(KEY, DATA_ID, b"", secoc.FRESHNESS_MAX)
    beyond = reference_frame(KEY, DATA_ID, b"", 0, carried=(secoc.FRESHNESS_MAX + 2) & 0xFFFF)
    assert rx.verify(beyond) == Verdict.OUT_OF_WINDOW
    assert rx.verify(last) == Verdict.AUTHENTIC


@pytest.mark.parametrize(
    ("change", "verdict"),
    [
        (lambda f: f[:19], Verdict.MALFORMED),
        (lambda f: f + b"\0", Verdict.MALFORMED),
        (lambda f: f[:8], Verdict.MALFORMED),  # a classical frame where a secured one belongs
        (lambda f: f[:19] + b"\1", Verdict.MALFORMED),  # padding
        (lambda f: bytes([f[0] ^ 0x80]) + f[1:], Verdict.MAC_FAILED),  # the PDU
        (lambda f: f[:12] + bytes([f[12] ^ 1]) + f[13:], Verdict.MAC_FAILED),  # the authenticator
        (lambda f: f[:8] + b"\0\0" + f[10:], Verdict.REPLAYED),  # freshness 0: not after the last
    ],
)
def test_a_changed_frame_is_refused_and_leaves_the_receiver_as_it_was(c, change, verdict):
    rx = Both(c)
    assert rx.verify(reference_frame(KEY, DATA_ID, b"\1\2", 1)) == Verdict.AUTHENTIC
    assert rx.verify(change(reference_frame(KEY, DATA_ID, b"\1\2", 2))) == verdict
    assert rx.verify(reference_frame(KEY, DATA_ID, b"\1\2", 2)) == Verdict.AUTHENTIC


def test_another_key_or_data_id_fails_the_mac(c):
    rx = Both(c)
    assert rx.verify(reference_frame(bytes(16), DATA_ID, b"\1", 1)) == Verdict.MAC_FAILED
    assert rx.verify(reference_frame(KEY, DATA_ID + 1, b"\1", 1)) == Verdict.MAC_FAILED


@settings(max_examples=200, deadline=None)
@given(
    script=st.lists(
        st.one_of(
            st.tuples(st.just("send"), st.binary(max_size=8)),
            st.tuples(st.just("lose"), st.integers(1, 40)),
            st.tuples(st.just("step"), st.integers(1, 5)),
            st.tuples(st.just("flip"), st.integers(0, 20 * 8 - 1)),
            st.tuples(st.just("replay"), st.integers(0, 30)),
            st.tuples(st.just("junk"), st.binary(min_size=0, max_size=24)),
        ),
        max_size=40,
    )
)
def test_no_frame_the_sender_did_not_authenticate_is_accepted(c, script):
    """Authentic frames (some lost), bit flips, replays and junk at both receivers: they agree, and every frame
    they accept is one the sender wrote, accepted at most once."""
    sender, rx = secoc.Sender(KEY, DATA_ID), Both(c)
    sent: list[bytes] = []
    accepted: set[bytes] = set()
    for action, arg in script:
        if action == "send":
            sent.append(sender.protect(arg))
            frames = [sent[-1]]
        elif action == "lose":
            for _ in range(arg):
                sent.append(sender.protect(b""))
            frames = []
        elif action == "step":
            rx.step(arg)
            frames = []
        elif action == "flip":
            base = bytearray(sent[-1] if sent else reference_frame(KEY, DATA_ID, b"", 1))
            base[arg // 8] ^= 1 << (arg % 8)
            frames = [bytes(base)]
        elif action == "replay":
            frames = [sent[-1 - arg]] if arg < len(sent) else []
        else:
            frames = [arg]
        for frame in frames:
            if rx.verify(frame) == Verdict.AUTHENTIC:
                assert frame in sent and frame not in accepted
                accepted.add(frame)


def test_after_a_long_silence_the_window_stops_at_half_the_carried_range(c):
    rx = Both(c)
    for _ in range(secoc.AHEAD_MAX + 5):  # past the cap: silent_steps stays at AHEAD_MAX
        rx.step()
    assert rx.py.silent_steps == rx.rx.silent_steps == secoc.AHEAD_MAX
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", secoc.AHEAD_MAX + 1)) == Verdict.REPLAYED  # looks behind
    assert rx.verify(reference_frame(KEY, DATA_ID, b"", secoc.AHEAD_MAX)) == Verdict.AUTHENTIC
