"""SIGTERM and SIGHUP as Ctrl-C; interrupts held back while a file is written."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from train.common.files import atomic_replace, atomic_write_text
from train.common.signals import Terminated, deferred_interrupts, terminate_as_interrupt


def _busy() -> None:
    for _ in range(10_000):  # a pending signal is handled between these bytecodes
        pass


def _signal_self(sig: int) -> None:
    os.kill(os.getpid(), sig)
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
