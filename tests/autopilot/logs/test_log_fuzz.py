"""Foreign logs never crash replay or report: truncated and bit-flipped copies of every real
log in ``../shared/logs`` (tlog, DataFlash, ULog) go through the CLI's own code.

Hypothesis draws the damage (bit flips anywhere or among the definitions at the start,
overwritten blocks, a cut end; derandomized, a bounded count per log) and hands the copy to
``dualduct replay`` or ``dualduct report`` as the command line runs them
(:func:`autopilot.cli.logs.replay_command`, :func:`~autopilot.cli.logs.report_command`): each
must exit 0 or 2 (a one-line reason on stderr), never raise. A process test per log runs
``python -m autopilot replay`` and ``report --out`` (plots too) on one damaged copy and checks
for no traceback.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from log_commands import run_cli
from processes import SHARED_LOG_NAMES, dualduct, shared_log

from autopilot.logs.ulog import CompleteReads

# damaged copies per log and run (Hypothesis, derandomized); a soak raises it
EXAMPLES = int(os.environ.get("DUALDUCT_LOG_FUZZ_EXAMPLES", 40))


def damaged(blob: bytes, flips: list[tuple[int, int]], blocks: list[tuple[int, int, int]],
            keep: float, head: bool = False) -> bytes:
    """``blob`` with bits flipped, blocks overwritten and its end cut.

    Parameters
    ----------
    flips : list of (position share in 1e-6, bit)
        Bits to flip, each at ``share * len(blob)`` (``head``: of its first eighth, where the
        definitions of a DataFlash or ULog file are).
    blocks : list of (position share in 1e-6, length, fill byte or -1 for noise)
        Blocks overwritten (zeros or 0xFF as erased flash leaves them, or seeded noise).
    keep : float
        Share of the damaged bytes kept (1.0: no cut).
    """
    out = bytearray(blob)
    n = len(out)
    span = max(1, n // 8) if head else n
    for share, bit in flips:
        out[share * span // 1_000_000] ^= 1 << bit
    for share, length, fill in blocks:
        at = share * n // 1_000_000
        end = min(n, at + length)
        if fill < 0:
            out[at:end] = np.random.default_rng(at).integers(0, 256, end - at,
                                                             dtype=np.uint8).tobytes()
        else:
            out[at:end] = bytes([fill]) * (end - at)
    return bytes(out[:int(round(keep * n))])


_SHARE = st.integers(0, 999_999)
DAMAGE = st.fixed_dictionaries({
    "flips": st.lists(st.tuples(_SHARE, st.integers(0, 7)), max_size=12),
    "blocks": st.lists(st.tuples(_SHARE, st.integers(1, 600), st.sampled_from([0, 0xFF, -1])),
                       max_size=2),
    "keep": st.one_of(st.just(1.0), st.floats(0.0, 1.0)),
    "head": st.booleans(),
})


def check_cli(path: Path, as_json: bool, commands: tuple[str, ...] = ("replay", "report")
              ) -> None:
    """Replay and report exit 0 (printing their result) or 2 (one line naming why)."""
    for command in commands:
        code, out, err = run_cli(command, path, as_json)
        assert code in (0, 2), (command, code, err)
        if code == 2:
            assert err.startswith("dualduct: ") and err.count("\n") == 1, err
        elif as_json:
            assert json.loads(out)["log"]["states"] >= 10


@pytest.mark.parametrize("name", SHARED_LOG_NAMES)
def test_every_shared_log_itself_replays_and_reports_or_says_why(name):
    check_cli(shared_log(name), as_json=True)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHARED_LOG_NAMES)
def test_damaged_copies_of_every_shared_log_never_crash_replay_or_report(name, tmp_path):
    blob = shared_log(name).read_bytes()
    copy = tmp_path / name

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture,
                                     HealthCheck.too_slow])
    @given(damage=DAMAGE, command=st.sampled_from(["replay", "report"]), as_json=st.booleans())
    def check(damage: dict, command: str, as_json: bool) -> None:
        copy.write_bytes(damaged(blob, **damage))
        check_cli(copy, as_json, (command,))

    check()


def test_damage_helper_flips_cuts_and_overwrites():
    blob = bytes(range(200))
    assert damaged(blob, [(0, 0), (500_000, 7)], [], 1.0)[:1] == b"\x01"
    assert damaged(blob, [(500_000, 7)], [], 1.0)[100] == 100 ^ 0x80
    assert damaged(blob, [], [(100_000, 5, 0)], 0.5) == blob[:20] + bytes(5) + blob[25:100]
    assert damaged(blob, [(500_000, 0)], [], 1.0, head=True)[12] == 13  # 200 // 8 * 0.5


@pytest.mark.process
@pytest.mark.parametrize("name", SHARED_LOG_NAMES)
def test_the_command_line_on_a_damaged_copy_prints_no_traceback(name, tmp_path):
    blob = shared_log(name).read_bytes()
    rng = np.random.default_rng(15)
    flips = [(int(s), int(b)) for s, b in zip(rng.integers(0, 1_000_000, 40),
                                              rng.integers(0, 8, 40), strict=True)]
    copy = tmp_path / name
    copy.write_bytes(damaged(blob, flips, [(600_000, 300, -1)], 0.93))
    for args in (("replay", str(copy)), ("report", str(copy), "--out", str(tmp_path / "out"))):
        r = dualduct(*args, timeout=180)
        assert r.returncode in (0, 2), r.stderr[-2000:]
        assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
        if r.returncode == 2:
            assert r.stderr.startswith("dualduct: ") and r.stderr.count("\n") == 1


def test_pyulog_seeks_after_a_read_cut_by_the_end_count_from_a_complete_read():
    # pyulog steps one byte past a corrupt header with seek(-2 - size, 1) after reading
    # 3 + size bytes; cut by the end of the file, that went back before the header, forever
    # (pyulog 1.3 _read_file_definitions, found by the damaged .ulg copies above)
    f = CompleteReads(bytes(100))
    f.seek(90)
    f.read(3)
    assert len(f.read(50)) == 7  # cut short by the end
    f.seek(-2 - 50, 1)
    assert f.tell() == 91  # one past the header, as pyulog means (BytesIO: 48)
    f.seek(10)
    f.read(5)
    f.seek(-2, 1)  # after a complete read, relative seeks are the plain ones
    assert f.tell() == 13
