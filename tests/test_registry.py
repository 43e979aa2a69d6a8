import msgspec
import numpy as np
import pytest

from tartarus_py.ipm.registry import PROGRAM_PARTS, ProgramRegistry, Untrusted, digest


def test_every_policy_compiles_and_its_digest_is_trusted():
    reg = ProgramRegistry.builtin()
    for name in PROGRAM_PARTS:
        prog = reg.program(name)
        assert prog.sha256 == digest(prog.source) and prog.sha256 in reg.trusted
        code = reg.load(prog)
        assert {"exchange", "ready", "choose"} <= set(vars(code))


def test_code_is_compiled_once_per_digest():
    reg = ProgramRegistry.builtin()
    prog = reg.program("random")
    copy = msgspec.msgpack.decode(msgspec.msgpack.encode(prog), type=type(prog))
    assert reg.load(prog) is reg.load(copy)


def test_tampered_source_is_untrusted():
    reg = ProgramRegistry.builtin()
    prog = reg.program("conscientious")
    evil = msgspec.structs.replace(prog, source=prog.source + "\nimport os\n")
    with pytest.raises(Untrusted, match="does not match"):
        reg.load(evil)
    resigned = msgspec.structs.replace(evil, sha256=digest(evil.source))
    with pytest.raises(Untrusted, match="untrusted digest"):
        reg.load(resigned)


def _choose(name, visited, candidates, seed=0):
    reg = ProgramRegistry.builtin()
    return reg.load(reg.program(name)).choose(visited, candidates, np.random.default_rng(seed))


def test_conscientious_prefers_unvisited_then_least_visited():
    assert _choose("conscientious", [1, 2, 3, 2], [2, 3, 4]) == 4
    assert _choose("conscientious", [1, 2, 3, 2, 3, 3], [2, 3]) == 2
    picks = {_choose("conscientious", [1, 2], [5, 6], seed=s) for s in range(30)}
    assert picks == {5, 6}  # ties at random


def test_least_recent_prefers_unvisited_then_oldest_visit():
    assert _choose("least-recent", [1, 2, 3], [1, 3, 9]) == 9
    # 1 was visited 3 times but longest ago; conscientious would pick 3 (visited twice).
    assert _choose("least-recent", [1, 1, 1, 3, 2, 3], [1, 3]) == 1
    assert _choose("conscientious", [1, 1, 1, 3, 2, 3], [1, 3]) == 3


def test_random_covers_all_candidates():
    assert {_choose("random", [1, 2, 3], [1, 2, 3], seed=s) for s in range(60)} == {1, 2, 3}


def test_fitness_triggered_waits_for_fitness_or_max_dwell():
    reg = ProgramRegistry.builtin()
    code = reg.load(reg.program("fitness-triggered"))
    params = {"dwell": 1, "trigger_fitness": 3.6, "max_dwell": 10}
    assert not code.ready(1, 3.0, params)
    assert code.ready(1, 3.7, params)
    assert code.ready(10, 0.0, params)
    assert not code.ready(0, 4.0, params)


def test_the_policy_names_config_offers_are_the_programs_the_registry_holds():
    from tartarus_py.core import policies
    from tartarus_py.ipm.registry import PROGRAM_PARTS

    assert policies.BUILT_IN == tuple(PROGRAM_PARTS)
