"""scenarios/body.py: the body contract's checker passes the arena's body and refuses each way
a body can break the contract; wrappers keep the contract and `arena_of` sees through them."""

import dataclasses

import numpy as np
import pytest

from tartarus_py.experiments.robots.bodies import Paced
from tartarus_py.scenarios.body import InArena, Reading, Wrapper, arena_of, check_body
from tartarus_py.scenarios.sim_body import SimBody


class Broken(Wrapper):
    """The arena's body with one thing wrong."""

    def __init__(self, how: str) -> None:
        super().__init__(SimBody())
        self.how, self.rng, self.stopped = how, np.random.default_rng(), False

    def reset(self, seed=None):
        r = self.body.reset(seed)
        if self.how == "ignores the seed":
            return dataclasses.replace(r, us=float(self.rng.uniform(0, 200)))
        return r

    def step(self, left, right):
        if self.how == "accepts any command":
            left, right = (min(1.0, max(-1.0, v)) if v == v else 0.0 for v in (left, right))
        r = self.body.step(left, right)
        if self.how == "returns a tuple":
            return (r.us, r.ls_left, r.ls_right, r.cs)
        if self.how == "reads out of scale":
            return dataclasses.replace(r, us=-1.0)
        if self.how == "reads a float colour":
            return dataclasses.replace(r, cs=3.5)
        if self.how == "keeps moving after stop" and self.stopped:
            return dataclasses.replace(r, speed_left=0.5)
        return r

    def stop(self):
        self.stopped = True
        self.body.stop()

    def __exit__(self, *exc):
        self.close()
        return self.how == "swallows exceptions"


def test_the_arena_body_and_a_paced_one_keep_the_contract():
    check_body(SimBody())
    check_body(Paced(SimBody(), 0.0), steps=5)


@pytest.mark.parametrize(
    "how, says",
    [
        ("ignores the seed", "twice gave"),
        ("returns a tuple", "not Reading"),
        ("reads out of scale", "sensor us read -1.0"),
        ("reads a float colour", "cs is float"),
        ("accepts any command", "was accepted"),
        ("keeps moving after stop", "still turn after stop()"),
        ("swallows exceptions", "swallowed an exception"),
    ],
)
def test_a_body_that_breaks_the_contract_is_told_how(how, says):
    with pytest.raises(AssertionError, match=says):
        check_body(Broken(how), steps=3)


def test_a_real_robot_is_not_asked_to_be_put_back():
    check_body(Broken("ignores the seed"), steps=3, seeded=False)


def test_arena_of_sees_a_simulated_body_through_its_wrappers_and_no_arena_in_a_real_one():
    sim = SimBody()
    assert isinstance(sim, InArena) and arena_of(sim) is sim
    assert arena_of(Paced(Paced(sim, 0.0), 0.0)) is sim

    class Real:
        def reset(self, seed=None):
            return Reading(100.0, 50.0, 50.0, 7)

    assert arena_of(Real()) is None and arena_of(Wrapper(Real())) is None
