"""Bus credentials and access control: only the owner of a topic may publish on it.

The simulator's session is the zenoh router; it authenticates every client by user name
and password (zenoh ``transport/auth/usrpwd``) and applies an access-control list
(zenoh ``access_control``, default deny) built here from the message registry:

- a role puts only on the topics it owns: ``epg/<role>/**`` and, for a participant,
  its time requests ``epg/time/request/<role>``; the recorder and observers put nothing;
- a role subscribes to (and is sent) only what it consumes: flight its inputs, the clock
  and the run end; ground the same; the recorder everything (``epg/**``); an observer
  everything but the bundles addressed to the run's components (a slow observer must not
  hold the run): the progress feed ``epg/sim/to/watch`` and a replay's plain topics;
- each role declares only its own liveliness token ``epg/alive/<role>``; an observer (a
  follower of ``epg replay --wait-for``, the orchestrator's progress monitor) any token
  but a component's; everyone may watch ``epg/alive/*``;
- the recorder answers queries on ``epg/recorder/history/<role>``, which only that role
  (a restarted flight or ground) may ask.

The router's own session (the simulator, or ``epg replay`` as router) is not subject to
the list: it is the owner of ``epg/sim/**``. A client without credentials, or with a wrong
password, cannot open its session; a put outside its rules is dropped by the router.

Credentials: one dictionary file ``bus-users.txt`` (``role:password`` lines, 32 random
hex bytes each, mode 0600 in a 0700 directory), which is both the router's
``dictionary_file`` and where each process reads its own password. ``epg run`` creates a
fresh one per run in the run folder and gives its children the directory (a path on the
command line, never a password); standalone ``epg sim/flight/ground/record/replay`` use
``--credentials DIR`` or the per-user default ``~/.config/epg/bus/`` (created on first
use). A file that group or others can read is refused, like ssh does.
"""
from __future__ import annotations

import functools
import json
import os
import secrets
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROLES = ("sim", "flight", "ground", "recorder", "observer")
COMPONENTS = ("sim", "flight", "ground", "recorder")
#: The bundle receivers that are the run's own components (``interfaces.bundle``): an
#: observer is never sent their bundles (:func:`access_control`).
RUN_BUNDLES = COMPONENTS
USERS_FILE = "bus-users.txt"
#: The recorder answers a restarted participant's query for its history here.
HISTORY = "epg/recorder/history/{role}"
DEFAULT_DIR = Path("~/.config/epg/bus")


class CredentialsError(ValueError):
    """Missing, unreadable or unsafe credentials (one line, for exit 2)."""


@dataclass(frozen=True)
class Credentials:
    """The bus users of one run (or of the per-user default)."""

    directory: Path
    passwords: dict

    @property
    def users_file(self) -> Path:
        return self.directory / USERS_FILE

    def password(self, role: str) -> str:
        if role not in self.passwords:
            raise CredentialsError(f"{self.users_file}: no bus user {role!r}")
        return self.passwords[role]


def create(directory: str | os.PathLike) -> Credentials:
    """Fresh random passwords for every role in ``DIRECTORY/bus-users.txt`` (0600); returns them.

    Written to a private temporary file, then hard-linked into place, which fails if the
    file exists: processes starting together never see a half-written file.
    """
    d = Path(directory).expanduser()
    d.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(d, 0o700)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".bus-users-")  # mode 0600
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write("".join(f"{role}:{secrets.token_hex(32)}\n" for role in ROLES))
        os.link(tmp, d / USERS_FILE)
    except FileExistsError:
        raise CredentialsError(f"{d / USERS_FILE}: already exists (credentials are made once per run)") from None
    finally:
        os.unlink(tmp)
    return load(d)


def load(directory: str | os.PathLike) -> Credentials:
    """The credentials in ``DIRECTORY/bus-users.txt``; CredentialsError if missing or unsafe."""
    d = Path(directory).expanduser()
    path = d / USERS_FILE
    try:
        st = path.stat()
        text = path.read_text(encoding="ascii")
    except FileNotFoundError:
        raise CredentialsError(f"--credentials: {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CredentialsError(f"--credentials: {path}: cannot read ({type(exc).__name__})") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise CredentialsError(f"--credentials: {path}: readable by group or others (chmod 600 it)")
    passwords = {}
    for line in text.splitlines():
        user, sep, pw = line.partition(":")
        if not sep or user not in ROLES or not pw:
            raise CredentialsError(f"--credentials: {path}: not a bus users file (role:password lines)")
        passwords[user] = pw
    return Credentials(d, passwords)


def default() -> Credentials:
    """The per-user credentials ``~/.config/epg/bus/`` (created on first use)."""
    d = DEFAULT_DIR.expanduser()
    if not (d / USERS_FILE).exists():
        try:
            create(d)
        except CredentialsError:
            pass  # another process created it at the same moment: use theirs
    return load(d)


def resolve(arg: str | None) -> Credentials:
    """Credentials from a ``--credentials DIR`` argument, or the per-user default."""
    return default() if arg is None else load(arg)


def role_of(name: str) -> str:
    """The bus role of a liveliness name: a component's own, else observer."""
    return name if name in COMPONENTS else "observer"


# ------------------------------------------------------------------------ access control
def owned_topics(role: str) -> list[str]:
    """Key expressions a role may put on."""
    if role in ("sim", "flight", "ground"):
        own = [f"epg/{role}/**"]
        if role != "sim":
            own.append(f"epg/time/request/{role}")
        return own
    return []


def owner_of(topic: str) -> str:
    """The one role allowed to publish on a topic (what the router enforces), or '?'."""
    parts = topic.split("/")
    if len(parts) >= 4 and parts[:3] == ["epg", "time", "request"]:
        return parts[3] if parts[3] in ("flight", "ground") else "?"
    return parts[1] if len(parts) >= 2 and parts[0] == "epg" and parts[1] in ("sim", "flight", "ground") else "?"


def consumed_topics(role: str) -> list[str]:
    """Key expressions a role may subscribe to (and be sent): a participant's inputs, the
    clock, the run end, its provisional grants and the answers of those it follows
    (``composition.followed_answers``)."""
    if role in ("flight", "ground"):
        from interfaces import topics
        from interfaces.component import input_topics
        from tools.runtime.composition import followed_answers, ports_of

        followed = {topics.TIME_REQUEST[q] for q in followed_answers().get(role, ())}
        return sorted(set(input_topics(ports_of(role))) | followed | {topics.CLOCK, topics.RUN_END,
                                                                                topics.PROVISIONAL.format(participant=role)})
    if role == "sim":
        from interfaces.component import input_topics
        from interfaces.messages import TimeRequestMsg
        from interfaces.registry import topics_of
        from tools.runtime.composition import ports_of

        return sorted(set(input_topics(ports_of("sim"))) | set(topics_of(TimeRequestMsg)))
    return ["epg/**"]


def bundle_receivers(topic: str) -> tuple[str, ...]:
    """Who a message on ``topic`` is bundled to (:mod:`interfaces.bundle`): each component that
    takes it (:func:`consumed_topics`, the table the access control applies), the recorder
    (everything) and, for the clock and the run end, ``watch`` (a progress display)."""
    from interfaces import topics
    from interfaces.bus import key_matches

    out = tuple(r for r in ("sim", "flight", "ground") if any(key_matches(k, topic) for k in _consumed(r)))
    out += ("recorder",)
    if topic in (topics.CLOCK, topics.RUN_END):
        out += ("watch",)
    return out


@functools.cache
def _consumed(role: str) -> tuple[str, ...]:
    return tuple(consumed_topics(role))


def access_control() -> dict:
    """zenoh ``access_control`` configuration (default deny) for every role."""
    from interfaces import bundle
    from interfaces.topics import ALIVE

    rules, subjects, policies = [], [], []
    watch = {"id": "watch_alive", "permission": "allow", "flows": ["ingress"],
             "messages": ["declare_liveliness_subscriber", "liveliness_query"], "key_exprs": [ALIVE.format(name="*")]}
    told = {"id": "told_alive", "permission": "allow", "flows": ["egress"],
            "messages": ["liveliness_token", "reply"], "key_exprs": [ALIVE.format(name="*")]}
    rules += [watch, told]
    for role in ROLES:
        ids = ["watch_alive", "told_alive"]
        put = owned_topics(role)
        if put:
            rules.append({"id": f"{role}_put", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
                          "key_exprs": put})
            ids.append(f"{role}_put")
        sub = consumed_topics(role)
        if role in ("sim", "flight", "ground"):  # the bundles addressed to it (interfaces.bundle)
            sub = sub + [bundle.key("*", role)]
        rules.append({"id": f"{role}_sub", "permission": "allow", "flows": ["ingress"],
                      "messages": ["declare_subscriber"], "key_exprs": sub})
        rules.append({"id": f"{role}_rx", "permission": "allow", "flows": ["egress"], "messages": ["put"],
                      "key_exprs": sub})
        ids += [f"{role}_sub", f"{role}_rx"]
        if role == "observer":
            # Never sent the run's own traffic (the bundles to its components, put with
            # congestion control "block"): a subscriber that does not keep up would hold the
            # run (each blocked put up to the bound) and, its link closed by the bound and
            # connecting again, could leave the simulator's put stuck inside zenoh for good
            # (zenoh issue #1876; seen 5 times in ~50 loaded runs). It keeps the progress feed
            # (``watch``, a few hundred small messages a run) and the plain topics of a replay.
            rules.append({"id": "observer_not_run_bundles", "permission": "deny", "flows": ["egress"],
                          "messages": ["put"], "key_exprs": [bundle.key("*", r) for r in RUN_BUNDLES]})
            ids.append("observer_not_run_bundles")
            rules.append({"id": "observer_token", "permission": "allow", "flows": ["ingress"],
                          "messages": ["liveliness_token"], "key_exprs": [ALIVE.format(name="*")]})
            rules.append({"id": "observer_no_component_token", "permission": "deny", "flows": ["ingress"],
                          "messages": ["liveliness_token"],
                          "key_exprs": [ALIVE.format(name=c) for c in COMPONENTS]})
            ids += ["observer_token", "observer_no_component_token"]
        else:
            rules.append({"id": f"{role}_token", "permission": "allow", "flows": ["ingress"],
                          "messages": ["liveliness_token"], "key_exprs": [ALIVE.format(name=role)]})
            ids.append(f"{role}_token")
        if role in ("flight", "ground"):  # a restarted participant asks the recorder for its history
            key = HISTORY.format(role=role)
            rules.append({"id": f"{role}_history", "permission": "allow", "flows": ["ingress"],
                          "messages": ["query"], "key_exprs": [key]})
            rules.append({"id": f"{role}_history_reply", "permission": "allow", "flows": ["egress"],
                          "messages": ["reply"], "key_exprs": [key]})
            ids += [f"{role}_history", f"{role}_history_reply"]
        if role == "recorder":
            key = HISTORY.format(role="*")
            rules.append({"id": "recorder_history", "permission": "allow", "flows": ["ingress"],
                          "messages": ["declare_queryable", "reply"], "key_exprs": [key]})
            rules.append({"id": "recorder_history_query", "permission": "allow", "flows": ["egress"],
                          "messages": ["query"], "key_exprs": [key]})
            ids += ["recorder_history", "recorder_history_query"]
        subjects.append({"id": role, "usernames": [role]})
        policies.append({"id": f"{role}_policy", "rules": ids, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def secure_router(conf, creds: Credentials) -> None:
    """Make a zenoh router config authenticate clients and apply the access-control list."""
    conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(creds.users_file)))
    conf.insert_json5("access_control", json.dumps(access_control()))


def secure_client(conf, creds: Credentials, role: str) -> None:
    """Give a zenoh client config the user name and password of ``role``."""
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(role))
    conf.insert_json5("transport/auth/usrpwd/password", json.dumps(creds.password(role)))
