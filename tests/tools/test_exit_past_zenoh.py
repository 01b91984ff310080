"""A process that used zenoh must not abort at exit (issue 9, "no loss"; seen on a loaded
machine: `epg run` printed 'done', then died with "FATAL: exception not rethrown", -6).

The abort happens when a Python thread is inside a zenoh call while the interpreter
finalises; the script below keeps four threads inside ``zenoh.open`` (to a port nobody
listens on) all the time, which aborts a plain exit every time on this machine."""
import subprocess
import sys
import textwrap

SPINNING_OPENS = textwrap.dedent("""
    import atexit, json, pathlib, sys, threading, time
    import zenoh
    from tools.cli import exit_past_zenoh

    def opener():
        while True:
            conf = zenoh.Config()
            conf.insert_json5("mode", json.dumps("client"))
            conf.insert_json5("connect/endpoints", json.dumps(["tcp/127.0.0.1:1"]))
            conf.insert_json5("connect/timeout_ms", json.dumps(5))
            try:
                zenoh.open(conf)
            except Exception:
                pass

    atexit.register(lambda: pathlib.Path(sys.argv[1]).write_text("atexit ran"))
    for _ in range(4):
        threading.Thread(target=opener, daemon=True).start()
    time.sleep(0.5)
    print("written before the exit", end="")
    sys.stderr.write("and to stderr")
    sys.exit(exit_past_zenoh(3))
""")


def test_a_thread_inside_zenoh_at_exit_neither_aborts_nor_loses_output_or_exit_code(tmp_path):
    """...and the atexit handlers still run (`epg bench mission`'s timers dump their figures there)."""
    for k in range(3):
        marker = tmp_path / f"atexit{k}"
        p = subprocess.run([sys.executable, "-c", SPINNING_OPENS, str(marker)], capture_output=True, text=True,
                           timeout=120)
        assert "FATAL" not in p.stderr
        assert p.returncode == 3, p.stderr
        assert p.stdout == "written before the exit"
        assert p.stderr == "and to stderr"
        assert marker.read_text() == "atexit ran"


def test_without_zenoh_the_exit_is_an_ordinary_return():
    code = "import sys; from tools.cli import exit_past_zenoh; sys.exit(exit_past_zenoh(5) + 1)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 6
    assert "zenoh" not in p.stderr
