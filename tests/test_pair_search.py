"""The order of the search for a two-part explanation (diagnose._best_pair), with the
simulations replaced by a table of what each step would find: the cheap tries come first
and the search stops at the first pair within the floor."""
from dataclasses import dataclass

import numpy as np
import pytest

import rotordrop.fitting.diagnose as diagnose_module
from rotordrop.fitting.diagnose import EXPLAINED, Ranked, _best_pair


@dataclass
class FakeCandidate:
    name: str
    size: int = 1
    kind: str = "effect"


def ranked(name, whitened):
    return Ranked(FakeCandidate(name), np.zeros(1), 0.1, None, True, whitened=whitened)


@pytest.fixture
def search(monkeypatch):
    """Runs _best_pair with a winner W (40 floor units), a runner-up R (45), the given
    whitened errors of the joint refits and of the second rounds (``sequential``, default
    a second at 8 floor units on top of its base: within POLISH_REACH); returns the pair
    found and the calls made."""
    def run(joints, seconds, sequential=8.0):
        calls = []

        def second_round(base, *args):
            calls.append(("second round on", base.name))
            return ranked(seconds[base.name], sequential) if base.name in seconds else None

        def joint_refit(model, first, second, *args):
            calls.append(("joint", first.name + "+" + second.name))
            return ranked(first.name + "+" + second.name, joints[first.name + "+" + second.name])

        monkeypatch.setattr(diagnose_module, "_second_round", second_round)
        monkeypatch.setattr(diagnose_module, "_joint_refit", joint_refit)
        monkeypatch.setattr(diagnose_module, "_polish", lambda best, *a: calls.append(("polish", best.name)))
        pair = _best_pair(None, [ranked("W", 40.0), ranked("R", 45.0)], 172.0, None, None, (), None,
                          lambda line: None, [])
        return pair, calls
    return run


def test_a_pair_within_the_floor_ends_the_search(search):
    pair, calls = search({"W+S": 1.0}, {"W": "S"})
    assert [p.name for p in pair[0]] == ["W", "S"] and pair[1].whitened <= EXPLAINED
    assert calls == [("second round on", "W"), ("joint", "W+S")]


def test_the_runner_up_is_paired_with_the_winners_second_before_a_round_of_its_own(search):
    pair, calls = search({"W+S": 7.0, "R+S": 1.0}, {"W": "S", "R": "T"})
    assert pair[1].name == "R+S"
    assert calls == [("second round on", "W"), ("joint", "W+S"), ("joint", "R+S")]


def test_the_runner_up_gets_its_own_round_when_the_direct_pair_fails_and_the_best_is_polished(search):
    pair, calls = search({"W+S": 7.0, "R+S": 6.0, "R+T": 3.0}, {"W": "S", "R": "T"})
    assert pair[1].name == "R+T"
    assert calls == [("second round on", "W"), ("joint", "W+S"), ("joint", "R+S"),
                     ("second round on", "R"), ("joint", "R+T"), ("polish", "R+T")]


def test_a_pair_far_from_the_floor_is_refitted_after_the_cheap_tries(search):
    # W+S starts at 20 floor units (beyond POLISH_REACH): the runner-up's direct pair first
    pair, calls = search({"W+S": 7.0, "R+S": 1.0}, {"W": "S", "R": "T"}, sequential=20.0)
    assert pair[1].name == "R+S"
    assert calls == [("second round on", "W"), ("joint", "R+S")]


def test_a_far_pair_waits_but_is_refitted_when_nothing_else_explains(search):
    pair, calls = search({"W+S": 2.0, "R+S": 6.0, "R+T": 5.0}, {"W": "S", "R": "T"}, sequential=20.0)
    assert pair[1].name == "W+S"
    assert calls == [("second round on", "W"), ("joint", "R+S"), ("second round on", "R"), ("joint", "R+T"),
                     ("joint", "W+S")]
