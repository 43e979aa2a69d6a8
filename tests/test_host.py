"""iPkt hosting (ipm/host.py) on nodes driven by the test harness, no backend."""

import numpy as np
from harness import REGISTRY, TASK, Harness, ipm_node, solved_weights

from tartarus_py.ipm.ipkt import IPkt, Payload
from tartarus_py.ipm.messages import Hello, HelloReply, Migrate


def _ipkt(fitness: float, weights=None, visited=(0,)) -> IPkt:
    weights = [0.5] * 13 if weights is None else weights
    return IPkt(
        id=0,
        program=REGISTRY.program("conscientious"),
        payload=Payload(weights=weights, fitness=fitness),
        visited=list(visited),
        hops=0,
        born=0.0,
    )


def _kinds(sent):
    return [type(m).__name__ for _, _, m in sent]


def test_one_migration_is_hello_replies_then_one_move():
    a, b, c = ipm_node(0), ipm_node(1), ipm_node(2)
    h = Harness([a, b, c], [(0, 1), (0, 2)])
    a.host.launch(0, "conscientious", 0.0)
    h.iterate(0)  # one complete iteration: the iPkt is ready, a hello round starts
    assert _kinds(h.sent) == ["Hello", "Hello"] and len(h.timers) == 1
    h.pump()
    assert _kinds(h.sent)[2:] == ["HelloReply", "HelloReply"]
    assert a.host.replies == {1, 2}
    h.fire_timers()
    move = h.sent[-1]
    assert isinstance(move[2], Migrate) and move[0] == 0 and move[1] in (1, 2)
    assert move[2].ipkt.visited == [0, move[1]] and move[2].ipkt.hops == 1
    assert a.host.residents == []
    h.pump()
    assert len(h.nodes[move[1]].host.residents) == 1


def test_a_reply_after_its_round_closed_is_counted_late_and_not_a_candidate():
    a, b, c = ipm_node(0), ipm_node(1), ipm_node(2)
    h = Harness([a, b, c], [(0, 1), (0, 2)])
    a.host.launch(0, "conscientious", 0.0)
    h.iterate(0)
    h.fire_timers()  # the window closes before any reply is delivered
    assert a.host.late_replies == 0 and len(a.host.residents) == 1
    h.pump()  # both replies come late: counted, and they move nothing
    assert a.host.late_replies == 2 and len(a.host.residents) == 1
    assert not any(isinstance(m, Migrate) for _, _, m in h.sent)
    a.host.on_reply(1, a.host.seq + 1)  # a round never opened: not ours, not counted
    a.host.on_reply(1, 0)
    assert a.host.late_replies == 2
    assert a.counters()["late_replies"] == 2


def test_only_hosts_send_hellos():
    nodes = [ipm_node(i) for i in range(4)]
    h = Harness(nodes, [(0, 1), (1, 2), (2, 3)])
    nodes[2].host.launch(0, "conscientious", 0.0)
    for _ in range(3):
        for i in range(4):
            h.iterate(i)
        h.pump()
        h.fire_timers()
        h.pump()
    hello_senders = {s for s, _, m in h.sent if isinstance(m, Hello)}
    holders = {s for s, _, m in h.sent if isinstance(m, Migrate)}
    assert hello_senders and hello_senders <= holders | {2}
    assert all(isinstance(m, (Hello, HelloReply, Migrate)) for _, _, m in h.sent)


def test_exchange_offers_a_fitter_payload_and_the_host_adopts_it_next_evaluation():
    host = ipm_node(5)
    target = solved_weights()
    fit, solved = TASK.evaluate(target)
    assert solved and fit > host.learner.es.fitness and not host.solved
    host.on_message(0.0, 0, Migrate(ipkt=_ipkt(fit, target.tolist())))
    # The evaluation under way when the iPkt arrived ran with another challenger ...
    host.on_iteration(0.0)
    assert host.host.residents[0].dwell == 0
    # ... the next one evaluates the offer, and the host adopts it.
    host.on_iteration(0.0)
    assert np.allclose(host.learner.es.champion, target) and host.solved
    assert host.host.residents[0].dwell == 1


def test_exchange_picks_up_a_fitter_host_champion():
    host = ipm_node(5)
    host.on_message(0.0, 0, Migrate(ipkt=_ipkt(-100.0)))
    carried = host.host.residents[0].ipkt.payload
    assert carried.fitness == host.learner.es.fitness
    assert carried.weights == host.learner.es.champion.tolist()


def test_isolated_host_keeps_its_ipkt_and_retries():
    a = ipm_node(0)
    h = Harness([a], [])
    a.host.launch(0, "conscientious", 0.0)
    h.iterate(0)
    h.fire_timers()
    assert len(a.host.residents) == 1 and not h.sent
    h.iterate(0)
    assert len(h.timers) == 1  # a new hello round


def test_failed_migration_keeps_the_ipkt_unchanged():
    a, b = ipm_node(0), ipm_node(1)
    h = Harness([a, b], [(0, 1)])
    a.host.launch(0, "conscientious", 0.0)
    h.iterate(0)
    h.pump()
    h.adj[0].clear()  # the link vanishes before the iPkt moves
    h.adj[1].clear()
    h.fire_timers()
    assert h.failed == 1
    (r,) = a.host.residents
    assert r.ipkt.visited == [0] and r.ipkt.hops == 0 and a.host.migrations == 0


def test_untrusted_ipkt_is_counted_and_not_run():
    import msgspec

    node = ipm_node(1)
    bad = _ipkt(9.0)
    bad = msgspec.structs.replace(
        bad,
        program=msgspec.structs.replace(
            bad.program, source=bad.program.source + "\nraise SystemExit\n"
        ),
    )
    assert node.on_message(0.0, 0, Migrate(ipkt=bad)) == []
    assert node.rejected["untrusted"] == 1 and node.host.residents == []
    assert node.learner._pending is None


def test_only_the_runs_own_ipkts_are_hosted_each_once_along_a_path_that_fits():
    """Conservation: ids 0..x-1 from their first hosts (the signed spec), never twice at one
    host, `visited` the iPkt's real path (first host .. sender, us) and not longer than a run
    allows. A compromised node's 900 new and duplicate iPkts were all kept and forwarded."""
    import msgspec

    def host(i):
        node = ipm_node(i)
        node.host.first_hosts, node.host.nodes, node.host.max_hops = (0, 3), 4, 20
        return node

    def arrive(node, src, **changes):
        ipkt = msgspec.structs.replace(_ipkt(0.1), **changes)
        before = dict(node.rejected)
        node.on_message(0.0, src, Migrate(ipkt=ipkt))
        return {k: v - before.get(k, 0) for k, v in node.rejected.items() if v != before.get(k, 0)}

    b = host(1)
    assert arrive(b, 0, visited=[0, 1], hops=1) == {}  # id 0 from its first host: taken
    assert arrive(b, 0, visited=[0, 1], hops=1) == {"ipkt-duplicate": 1}
    assert arrive(b, 3, id=1, visited=[3, 1], hops=1) == {}
    for bad in (
        dict(id=2, visited=[0, 1], hops=1),  # not an id of the run
        dict(id=0, visited=[3, 1], hops=1),  # id 0 did not start at 3
        dict(id=0, visited=[0, 2], hops=1),  # not addressed to this host
        dict(id=0, visited=[0, 2, 1], hops=2),  # the sender is not the path's last host
        dict(id=0, visited=[0, 1], hops=5),  # hops and path disagree
        dict(id=0, visited=[0, 9, 0, 1], hops=3),  # a node the run does not have
        dict(id=0, visited=[0] + [2, 0] * 20 + [1], hops=41),  # longer than the run allows
    ):
        c = host(1)
        assert arrive(c, 0, **bad) == {("ipkt-id" if bad["id"] == 2 else "ipkt-visited"): 1}, bad
        assert c.host.residents == []
