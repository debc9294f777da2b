"""The command line (CONTRACT §4): exit statuses, error messages, and the shared contract
checker (``../shared/tools/check_contract.py``) on what ``railvib run`` writes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import SCENARIOS, SHARED, load_raw

BIN = Path(sys.executable).parent
CHECKER = SHARED / "tools" / "check_contract.py"


def railvib(*args: str, **kw) -> subprocess.CompletedProcess:
    """The installed ``railvib`` as a process (interpreter start and imports: ~0.9 s of
    CPU each)."""
    return subprocess.run([str(BIN / "railvib"), *args], capture_output=True, text=True, **kw)


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """``railvib ARGS`` in this process: ``(exit status, stdout, stderr)``. The console
    script is ``app.cli:program``, ``sys.exit(main())``, so main's return value (or the
    SystemExit of ``--help``/``--version``) is the process's exit status; the installed
    command runs as a process in test_validate_ok_and_invalid, the version check and the
    contract checker."""
    from app.cli import main

    capsys.readouterr()
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    out, err = capsys.readouterr()
    return code, out, err


def test_validate_ok_and_invalid(tmp_path, capsys):
    """The valid file in this process, the invalid one through the installed command (its
    exit status and the fields on stderr)."""
    code, _, err = cli(capsys, "validate", str(SCENARIOS / "tram_slab_soft_ground.json"))
    assert code == 0, err
    doc = load_raw("ballasted_two_layer_continuous")
    doc["vehicle"]["wheelset_mass"] = -1
    doc["track"]["rail"]["area"] = "76 cm^3"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    r = railvib("validate", str(bad))
    assert r.returncode == 2
    assert "vehicle.wheelset_mass:" in r.stderr and "track.rail.area:" in r.stderr


@pytest.mark.parametrize("content", ["{", '{"speed": NaN}', "", "[]"])
def test_run_on_bad_files_exits_2(tmp_path, capsys, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    code, _, err = cli(capsys, "run", str(bad), "-o", str(tmp_path / "out.json"))
    assert code == 2, err
    assert not (tmp_path / "out.json").exists()


def test_missing_file_exits_2(tmp_path, capsys):
    code, _, err = cli(capsys, "validate", str(tmp_path / "nope.json"))
    assert code == 2 and "no such file" in err


def test_run_writes_a_result_document(tmp_path, capsys):
    out = tmp_path / "r.json"
    code, _, err = cli(capsys, "run", str(SCENARIOS / "ballasted_two_layer_continuous.json"),
                       "-o", str(out))  # fmt: skip
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["schema_version"] == 1
    assert doc["scenario"]["speed"] == pytest.approx(100 / 3.6)
    assert "%" in err  # progress was shown


def test_submit_to_a_dead_server_exits_1(tmp_path, capsys, monkeypatch):
    """Exit 1 once the transport's connection retries (3) are spent. Their backoff
    (httpcore's 0, 0.5 and 1 s: 1.5 s of this test's wall) is not under test: none here."""
    from httpcore._backends.sync import SyncBackend
    from httpcore._sync import connection

    monkeypatch.setattr(connection, "RETRIES_BACKOFF_FACTOR", 0.0)
    connects: list[int] = []
    connect_tcp = SyncBackend.connect_tcp

    def counted(self, *args, **kwargs):
        connects.append(kwargs.get("port"))
        return connect_tcp(self, *args, **kwargs)

    monkeypatch.setattr(SyncBackend, "connect_tcp", counted)
    code, _, _ = cli(capsys, "submit", str(SCENARIOS / "tram_slab_soft_ground.json"),
                     "--url", "http://127.0.0.1:9")  # fmt: skip
    assert code == 1
    assert connects == [9] * 4  # the first connect and its 3 retries


def railvib_in_process(*args: str) -> subprocess.CompletedProcess:
    """``railvib ARGS`` run as the console script runs it (``sys.exit(main())``),
    in this process, its output captured: what the shared checker's ``railvib`` returns,
    without an interpreter start and the imports (~0.9 s of CPU) per call."""
    import contextlib
    import io

    from app.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return subprocess.CompletedProcess(["railvib", *args], code, out.getvalue(), err.getvalue())


@pytest.mark.slow  # one run of a shared scenario
def test_contract_checker_passes(monkeypatch, capsys):
    """The shared checker validates every scenario and runs one through ``railvib run``
    (the others run through the service in ``test_service_e2e.py``, whose result
    documents are checked with the same checker's series rules). Its rules and its
    ``main`` as written; only its ``railvib`` (a process of the installed command per
    call: 8.8 of the test's 10 s of CPU) is :func:`railvib_in_process`. The installed
    command itself runs as a process in ``test_validate_ok_and_invalid`` and
    ``test_help_documents_every_argument_and_version``."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("check_contract", CHECKER)
    checker = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(checker)
    monkeypatch.setattr(checker, "railvib", railvib_in_process)
    monkeypatch.setattr(sys, "argv", [str(CHECKER), "--run", "metro_slab_resilient_wheel"])
    with pytest.raises(SystemExit) as exit_:
        checker.main()
    out = capsys.readouterr().out
    assert exit_.value.code == 0, out[-4000:]
    assert "ok    run metro_slab_resilient_wheel.json" in out and "0 problem(s)" in out


def test_assess_is_a_railvib_subcommand(tmp_path, capsys):
    code, out, _ = cli(capsys, "assess", "--help")
    assert code == 0 and "--quantity" in out
    f = tmp_path / "s.csv"
    f.write_text("time,v\n0,0\n0.001,nan\n")
    code, _, err = cli(capsys, "assess", "--quantity", "velocity", str(f))
    assert code == 2 and "3" in err  # line 3 holds the NaN


def test_help_documents_every_argument_and_version(capsys):
    """Issue 15: ``--version``, examples in the epilog, every argument with a help text."""
    import argparse

    from app.cli import build_parser

    r = railvib("--version")
    assert r.returncode == 0 and r.stdout.startswith("railvib ")
    parser = build_parser()
    assert "examples:" in parser.epilog
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in subs.choices.items():
        if name != "assess":  # its own parser (app.assess), checked below
            assert "example" in (sub.epilog or ""), name
        for action in sub._actions:
            assert action.help, (name, action.dest)
    assert "examples:" in cli(capsys, "assess", "--help")[1]


def test_submit_finds_the_server_from_railvib_port_and_host(monkeypatch):
    from app.cli import default_server_url

    monkeypatch.delenv("RAILVIB_HOST", raising=False)
    monkeypatch.delenv("RAILVIB_PORT", raising=False)
    assert default_server_url() == "http://127.0.0.1:8000"
    monkeypatch.setenv("RAILVIB_PORT", "8123")
    monkeypatch.setenv("RAILVIB_HOST", "0.0.0.0")  # what serve listens on, reached locally
    assert default_server_url() == "http://127.0.0.1:8123"
    monkeypatch.setenv("RAILVIB_HOST", "10.1.2.3")
    assert default_server_url() == "http://10.1.2.3:8123"


def _fake_server(answers):
    """An httpx client whose GET /v1/jobs/{id} answers come from ``answers`` in turn
    (an int is that HTTP status, an exception is raised, a dict is the job)."""
    import httpx

    seen = []

    def handler(request):
        seen.append(request.url.path)
        answer = answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        if isinstance(answer, int):
            return httpx.Response(answer, json={"title": "down"})
        return httpx.Response(200, json=answer)

    return httpx.Client(base_url="http://test", transport=httpx.MockTransport(handler)), seen


def test_submit_wait_retries_failed_polls_with_backoff(monkeypatch, capsys):
    """A poll that fails (connection reset, 503 while the database restarts) is retried
    after 0.5 s, then 1 s, ... instead of ending the wait; the message says so."""
    import argparse

    import httpx

    from app import cli

    pauses = []
    monkeypatch.setattr(cli.time, "sleep", pauses.append)
    client, seen = _fake_server(
        [httpx.ConnectError("reset"), 503, {"id": "j", "status": "succeeded"}]
    )
    args = argparse.Namespace(poll=0.5, timeout=60.0, output=None)
    assert cli._wait(client, "http://test", {"id": "j", "status": "queued"}, args) == 0
    assert len(seen) == 3
    assert pauses[1:] == [cli.RETRY_FIRST_S, 2 * cli.RETRY_FIRST_S]
    err = capsys.readouterr().err
    assert "waiting for job j at http://test" in err and err.count("retrying in") == 2


def test_submit_wait_polls_fast_at_first(monkeypatch):
    """Issue 13 item 14: --wait added 2.6-3.8 s to a 0.2 s job. Polls now start 0.05 s
    apart and grow by 1.5 up to --poll: a job that is done at the third poll has been
    waited for 0.05 + 0.075 + 0.1125 = 0.24 s of pauses, whatever --poll is."""
    import argparse

    from app import cli

    pauses = []
    monkeypatch.setattr(cli.time, "sleep", pauses.append)
    running = {"id": "j", "status": "running", "progress": 0.5}
    client, _ = _fake_server([running, running, {"id": "j", "status": "succeeded"}])
    args = argparse.Namespace(poll=2.0, timeout=60.0, output=None)
    assert cli._wait(client, "http://test", {"id": "j", "status": "queued"}, args) == 0
    assert pauses == pytest.approx([0.05, 0.075, 0.1125])
