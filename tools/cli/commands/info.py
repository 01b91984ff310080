"""`epg info LOG.mcap`: topics, message counts, simulated time range, manifest."""
from __future__ import annotations

import json
from tools.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("info", help="show topics, counts, simulated time range and manifest of a log")
    p.add_argument("log", help="MCAP file")
    p.add_argument("--scenario", action="store_true", help="also print the scenario text of the manifest")
    p.add_argument("--recover", action="store_true",
                   help="first salvage the complete messages of a damaged log (as epg recover), then show that")
    p.add_argument("-o", "--out", default=None, help="with --recover: file to write (default LOG.recovered.mcap)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from interfaces.timeutil import ns_to_iso
    from tools.runtime.mcap_io import log_summary, read_metadata
    from tools.cli.runargs import checked_log

    if args.recover:
        from tools.cli.commands.recover import recover

        dst, r = recover(args.log, args.out)
        if not r["messages"]:
            return 1
        args.log = str(dst)
    try:
        path = checked_log(args.log)
        summary = log_summary(str(path))
    except InputError as exc:
        raise InputError(f"{exc}; epg info --recover {args.log} salvages its complete messages") from None
    if summary is None or summary.statistics is None:
        raise InputError(f"{path}: MCAP file has no summary (writer killed?); epg info --recover {path} "
                         "salvages its complete messages")
    st = summary.statistics
    print(f"file        {path} ({path.stat().st_size / 1e6:.2f} MB)")
    print(f"messages    {st.message_count}")
    print(f"sim time    {ns_to_iso(st.message_start_time)} .. {ns_to_iso(st.message_end_time)} "
          f"({(st.message_end_time - st.message_start_time) / 86400e9:.3f} days)")
    print("topics")
    for cid, n in sorted(st.channel_message_counts.items(), key=lambda kv: summary.channels[kv[0]].topic):
        ch = summary.channels[cid]
        print(f"  {ch.topic:34s} {n:9d}  {summary.schemas[ch.schema_id].name}")
    meta = read_metadata(str(path))
    man = meta.get("manifest", {})
    if man:
        print("manifest")
        for k in ("scenario_name", "scenario_path", "seed", "mode", "git_revision", "python", "command_line"):
            if k in man:
                print(f"  {k:16s} {man[k]}")
        if "package_versions" in man:
            print(f"  {'packages':16s} " + ", ".join(f"{k} {v}" for k, v in json.loads(man["package_versions"]).items()))
        if args.scenario:
            print(man.get("scenario_text", ""))
    cc = meta.get("count_check")
    if cc:
        status = json.loads(cc.get("run_end_status", '"missing"'))
        reason = json.loads(cc.get("run_end_reason", '""'))
        print(f"run         {status}: {reason}")
        if json.loads(cc["ok"]):
            print("count check ok: every published message was recorded")
        elif status in ("interrupted", "missing") and json.loads(cc["differences"]) == {}:
            print("count check not possible: no RunEnd was recorded (the run did not reach its end)")
        else:
            print(f"count check FAILED: {cc['differences']}")
        rejected = json.loads(cc.get("rejected", "{}"))
        if rejected:
            print(f"rejected    {sum(rejected.values())} messages on epg/_rejected ("
                  + ", ".join(f"{k}: {n}" for k, n in rejected.items()) + ")")
    elif "salvage" in meta:
        sv = meta["salvage"]
        print(f"salvaged    {sv.get('messages')} messages from {sv.get('source')} (the run's end was not "
              f"recorded: interrupted{'; stopped at ' + sv['stopped'] if sv.get('stopped') else ''})")
    else:
        print("run         interrupted: the log has no count check (the recorder did not finish it)")
    return 0
