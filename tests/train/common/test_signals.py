"""SIGTERM and SIGHUP as Ctrl-C; interrupts held back while a file is written."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from train.common.files import atomic_replace, atomic_write_text
from train.common.signals import Terminated, deferred_interrupts, terminate_as_interrupt


@pytest.fixture(autouse=True)
def default_hangup() -> Iterator[None]:
    """SIGHUP's default action for the test, as a terminal's shell gives it.

    Under ``nohup`` (CI's runner, a background job) the process inherits an
    ignored SIGHUP, which :func:`terminate_as_interrupt` keeps ignored
    (SIGINT: ``tests/train/conftest.py``).
    """
    before = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGHUP, before)


def _busy() -> None:
    for _ in range(10_000):  # a pending signal is handled between these bytecodes
        pass


def _signal_self(sig: int) -> None:
    # To this thread: delivered before pthread_kill returns (os.kill to the process
    # may reach another thread, pytest-xdist's for one, later than the loop ends).
    signal.pthread_kill(threading.get_ident(), sig)
    _busy()


def _kill_under_terminate(sig: int) -> None:
    with terminate_as_interrupt():
        _signal_self(sig)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_terminate_as_interrupt_raises_a_keyboard_interrupt(sig: signal.Signals) -> None:
    before = signal.getsignal(sig)
    with pytest.raises(KeyboardInterrupt) as info:
        _kill_under_terminate(sig)
    assert isinstance(info.value, Terminated)
    assert info.value.signum == sig
    assert signal.getsignal(sig) == before  # restored


def test_an_ignored_hangup_stays_ignored() -> None:
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as nohup leaves it
    with terminate_as_interrupt():
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        _signal_self(signal.SIGHUP)  # nothing happens
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN


def test_an_interrupt_during_a_deferred_block_arrives_after_it() -> None:
    done = []

    def block() -> None:
        with deferred_interrupts():
            _signal_self(signal.SIGINT)
            done.append("end of block")

    with pytest.raises(KeyboardInterrupt):
        block()
    assert done == ["end of block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_or_sigterm_while_a_file_is_written_leaves_it_complete(tmp_path: Path) -> None:
    path = tmp_path / "model.zip"

    def write(tmp: Path) -> None:
        with tmp.open("w") as handle:
            handle.write("first half ")
            _signal_self(signal.SIGINT)  # Ctrl-C in the middle of the save
            handle.write("second half")

    with pytest.raises(KeyboardInterrupt):
        atomic_replace(path, write)
    assert path.read_text() == "first half second half"

    def write_config() -> None:
        with terminate_as_interrupt(), deferred_interrupts():
            _signal_self(signal.SIGTERM)
            atomic_write_text(tmp_path / "config.yaml", "a: 1\n")

    with pytest.raises(Terminated):
        write_config()
    assert (tmp_path / "config.yaml").read_text() == "a: 1\n"
    assert list(tmp_path.glob(".*tmp*")) == []
