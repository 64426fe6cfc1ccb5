"""The command line's torch thread count: the CPUs the load leaves free, unless the user chose one."""

from __future__ import annotations

import pytest
import torch as th

import sb3_prmorl.threads as threads
from sb3_prmorl.threads import auto_thread_count, configure_torch_threads


@pytest.fixture
def restore_threads(monkeypatch):
    for variable in threads.THREAD_VARIABLES:
        monkeypatch.delenv(variable, raising=False)
    before = th.get_num_threads()
    yield
    th.set_num_threads(before)


@pytest.mark.parametrize(
    ("cpus", "load", "expected"),
    [
        (2, 0.0, 2),
        (2, 0.15, 2),
        (2, 0.4, 1),  # one other job that started less than a minute ago
        (2, 1.0, 1),
        (2, 1.6, 1),
        (2, 3.5, 1),
        (16, 4.2, 12),
        (16, 4.3, 11),
        (1, 0.0, 1),
    ],
)
def test_leaves_the_busy_cores_to_other_jobs(cpus, load, expected):
    assert auto_thread_count(cpus, load) == expected


def test_auto_follows_the_load(restore_threads, monkeypatch):
    monkeypatch.setattr(threads, "available_cpus", lambda: 2)
    monkeypatch.setattr(threads, "load_average", lambda: 1.1)
    assert configure_torch_threads() == (1, "auto: load average 1.10 on 2 CPUs")
    assert th.get_num_threads() == 1
    monkeypatch.setattr(threads, "load_average", lambda: 0.1)
    assert configure_torch_threads()[0] == 2 and th.get_num_threads() == 2


def test_the_users_choice_wins(restore_threads, monkeypatch):
    monkeypatch.setattr(threads, "load_average", lambda: 5.0)
    th.set_num_threads(2)
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    assert configure_torch_threads() == (2, "OMP_NUM_THREADS")
    assert th.get_num_threads() == 2
    assert configure_torch_threads(3) == (3, "--threads") and th.get_num_threads() == 3
    with pytest.raises(ValueError, match="must be >= 1"):
        configure_torch_threads(0)


def test_cli_option(restore_threads, capsys):
    from sb3_prmorl.cli import main

    with pytest.raises(SystemExit) as exit_info:  # the parser refuses it, in one line
        main(["train", "--threads", "0"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err == "sb3-prmorl train: error: argument --threads: invalid positive int value: '0'\n"
