"""Router accounts and the rules that bind them (docs/zenoh.md, "The router's rules"): node
accounts and their derived passwords, host agents' and chained routers' accounts, and the
deny-by-default ACL a router is given."""

from __future__ import annotations

import hmac
import re
from typing import Any

from tartarus_py.backends.zenoh.hosts import valid_host_name
from tartarus_py.config import ZenohSettings

__all__ = [
    "HOST_PREFIX",
    "RELAY_PREFIX",
    "account_id",
    "host_of_account",
    "node_account",
    "node_acl",
    "node_password",
    "pack_account",
]


def node_account(z: ZenohSettings, node: int) -> str:
    """The zenoh user of node `node`: `<node-user>-<id>` (default `node-<id>`)."""
    return f"{z.node_user or 'node'}-{node}"


def pack_account(z: ZenohSettings, first: int, last: int) -> str:
    """The zenoh user of a packed process hosting ids first..last: `<node-user>-<first>..<last>`
    (a lone node's account when it hosts one)."""
    return node_account(z, first) if first == last else f"{z.node_user or 'node'}-{first}..{last}"


def account_id(z: ZenohSettings, user: str) -> int:
    """The node id of node account `user` (`<node-user>-<id>`), or -1 for any other user."""
    m = _ACCOUNT.match(user or "")
    return int(m.group("id")) if m and m.group("prefix") == (z.node_user or "node") else -1


def node_password(master: str, account: str) -> str:
    """Node account `account`'s password, derived from the node master password: a node is
    given its own, never the master, so it cannot log in as another (docs/zenoh.md)."""
    return hmac.new(
        master.encode(), b"tartarus node account\0" + account.encode(), "sha256"
    ).hexdigest()


_ACCOUNT = re.compile(r"^(?P<prefix>.+)-(?P<id>[0-9]{1,9})$")
_PACK = re.compile(r"^(?P<prefix>.+)-(?P<first>[0-9]{1,9})\.\.(?P<last>[0-9]{1,9})$")


def _rule(rid: str, flow: str, messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {
        "id": rid,
        "permission": "allow",
        "flows": [flow],
        "messages": messages,
        "key_exprs": keys,
    }


RELAY_PREFIX = "router-"  # accounts of chained routers (`tartarus router --connect --user`)
HOST_PREFIX = "host-"  # accounts of host agents: host-<name> speaks for host <name> only


def host_of_account(user: str) -> str:
    """The host name that account `user` speaks for (`host-<name>`), or ''."""
    name = user[len(HOST_PREFIX) :] if user.startswith(HOST_PREFIX) else ""
    return name if valid_host_name(name) else ""


def _host_rules(name: str) -> list[dict[str, Any]]:
    """Host agent `name` may offer under its own name and hear only what is said to it."""
    h = f"tartarus/host/{name}"
    return [
        _rule(f"h-{name}-offer", "ingress", ["put"], [f"{h}/offer"]),
        _rule(f"h-{name}-sub", "ingress", ["declare_subscriber"], [f"{h}/*"]),
        _rule(f"h-{name}-hear", "egress", ["put"], [f"{h}/*"]),
        _rule(f"h-{name}-interest", "egress", ["declare_subscriber"], [f"{h}/offer"]),
    ]


def _own_rules(name: str, ids: range) -> list[dict[str, Any]]:
    """What the account of node ids `ids` (one, or a packed process's) may do: put only as
    those senders, hear only their inboxes and shares, declare only their tokens."""
    t = "tartarus/*"
    each = lambda *forms: [f.format(t=t, i=i) for f in forms for i in ids]  # noqa: E731
    return [
        _rule(f"n{name}-put", "ingress", ["put"],
              each("{t}/node/*/rx/{i}", "{t}/node/*/now/{i}", "{t}/status/{i}",
                   "{t}/report/{i}")),
        _rule(f"n{name}-sub", "ingress", ["declare_subscriber"],
              each("{t}/node/{i}/rx/*", "{t}/node/{i}/now/*", "{t}/topo/{i}")),
        _rule(f"n{name}-topo", "ingress", ["query"], each("{t}/topo/{i}")),  # its own shares
        _rule(f"n{name}-token", "ingress", ["liveliness_token"], each("{t}/alive/{i}")),
        _rule(f"n{name}-join", "ingress", ["query"], each("{t}/join/{i}")),  # claims its own id
        _rule(f"n{name}-inbox", "egress", ["put"],
              each("{t}/node/{i}/rx/*", "{t}/node/{i}/now/*")),
    ]  # fmt: skip


def node_acl(controller: str, users: list[str], node_prefix: str) -> dict[str, Any]:
    """A deny-by-default access control (docs/zenoh.md, "The router's rules").

    The controller (`controller`, and the launcher itself, which is the router) may do
    anything. Node i (`<node_prefix>-<i>`) may put only on keys that name it as the sender
    (its frames in any inbox, its status, its report), listen only on its own inbox, its own
    share of the topology and control, declare only its own token, and ask the spec, its
    own topology and the join queryables; a packed process (`<node_prefix>-<first>..<last>`)
    may do so for each id it hosts, and no other. A host agent (`host-<name>`) may only offer under
    its own name and hear what is said to it; a chained router (`router-<name>`) carries its
    clients' frames and is trusted as the controller is. Any other user may only listen to
    control, every node's topology and the controller's snapshots and ask those queryables
    (an observer, or a node that has not logged in as its own account). Nothing else, and
    not the admin space, is open to anyone but the controller.
    """
    t = "tartarus/*"
    shared = [
        _rule("ask", "ingress", ["query"], [f"{t}/spec", f"{t}/join"]),
        # Anyone may listen to the controller's snapshots (an observer: watch.py); nobody but
        # the controller may put there, as on ctl and topo.
        _rule("listen", "ingress", ["declare_subscriber"], [f"{t}/ctl", f"{t}/watch"]),
        _rule("hear", "egress", ["put"], [f"{t}/ctl", f"{t}/topo/*", f"{t}/watch"]),
        _rule(
            "answers",
            "egress",
            ["reply"],
            [f"{t}/spec", f"{t}/topo/*", f"{t}/join", f"{t}/join/*"],
        ),
        # What exists (subscribers, queryables): a publisher's matching needs to know.
        _rule(
            "interest",
            "egress",
            ["declare_subscriber", "declare_queryable"],
            ["tartarus/**"],
        ),
    ]
    rules = list(shared)
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    guests = []
    trusted = [controller] if controller else []
    for user in users:
        m = _ACCOUNT.match(user)
        if user == controller:
            continue
        if user.startswith(RELAY_PREFIX):
            trusted.append(user)  # a chained router carries all its clients' frames
            continue
        host = host_of_account(user)
        if host:
            rules += _host_rules(host)
            subjects.append({"id": f"s-{user}", "usernames": [user]})
            ids = [r["id"] for r in _host_rules(host)]
            policies.append({"id": f"p-{user}", "rules": ids, "subjects": [f"s-{user}"]})
            continue
        p = _PACK.match(user)
        if p and p.group("prefix") == node_prefix and int(p["first"]) <= int(p["last"]):
            ids = range(int(p["first"]), int(p["last"]) + 1)  # a packed process (pack.py)
            name = f"{p['first']}-{p['last']}"
        elif m and m.group("prefix") == node_prefix:
            ids = range(int(m["id"]), int(m["id"]) + 1)
            name = m["id"]
        else:
            guests.append(user)
            continue
        own = _own_rules(name, ids)
        rules += own
        subjects.append({"id": f"s-{user}", "usernames": [user]})
        policies.append(
            {
                "id": f"p-{user}",
                "rules": [r["id"] for r in (*shared, *own)],
                "subjects": [f"s-{user}"],
            }
        )
    if guests:  # an observer, or a node without an account of its own: any node's share
        seen = [
            _rule("g-topo", "ingress", ["declare_subscriber", "query"], [f"{t}/topo/*"]),
        ]
        rules += seen
        subjects.append({"id": "guests", "usernames": guests})
        policies.append(
            {
                "id": "p-guests",
                "rules": [r["id"] for r in (*shared, *seen)],
                "subjects": ["guests"],
            }
        )
    if trusted:
        rules.append(
            {
                "id": "controller",
                "permission": "allow",
                "flows": ["ingress", "egress"],
                "messages": [
                    "put", "delete", "declare_subscriber", "query", "declare_queryable",
                    "reply", "liveliness_token", "declare_liveliness_subscriber",
                    "liveliness_query",
                ],
                "key_exprs": ["tartarus/**", "@/**"],
            }
        )  # fmt: skip
        subjects.append({"id": "s-controller", "usernames": trusted})
        policies.append(
            {"id": "p-controller", "rules": ["controller"], "subjects": ["s-controller"]}
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
