"""Protocols as data: shipped files complete and described, every kind of error refused in one line."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from colearn_cli.core.protocol import PROTOCOL_DIR, SCHEMA, ProtocolError, load_protocol


def test_thesis_protocol_is_the_thesis_study():
    p = load_protocol("thesis")
    assert (p.sets, p.set_seconds, p.episode_seconds) == (4, 600.0, 20.0)
    assert (p.success_reward, p.failure_reward, p.step_penalty) == (10.0, -10.0, -1.0)
    assert (p.alpha, p.gamma, p.lam) == (0.3, 0.9, 0.8)
    assert p.epsilon_rule == "text" and p.decomposition is True
    assert p.questionnaire == "fluency-15" and p.interview is True


def test_quick_protocol_is_the_same_method_with_one_minute_sets():
    q, t = load_protocol("quick"), load_protocol("thesis")
    assert q.set_seconds == 60.0 and q.sets == 4
    assert {k: v for k, v in q.values.items() if k != "set_seconds"} == {
        k: v for k, v in t.values.items() if k != "set_seconds"
    }


def test_every_value_in_the_thesis_file_carries_unit_and_source():
    data = tomllib.loads((PROTOCOL_DIR / "thesis.toml").read_text())
    seen = set()
    for body in data.values():
        if not isinstance(body, dict):
            continue
        for key, entry in body.items():
            assert set(entry) >= {"value", "unit", "source"}, key
            assert entry["unit"] == SCHEMA[key].unit
            assert entry["source"] in ("thesis", "default")
            seen.add(key)
    assert seen == set(SCHEMA)
    # docs/method.md: alpha, gamma, lambda are not given by the thesis
    assert {
        k for k in ("alpha", "gamma", "lambda") if data["learning"][k]["source"] == "default"
    } == {"alpha", "gamma", "lambda"}


def write(tmp_path: Path, body: str) -> Path:
    f = tmp_path / "p.toml"
    f.write_text('name = "p"\n' + body)
    return f


@pytest.mark.parametrize(
    "body, needle",
    [
        (
            "[learning]\nalpha = 1.5\n",
            "learning.alpha = 1.5 is out of range; allowed: a number, 0 < alpha <= 1",
        ),
        (
            "[study]\nsets = 0\n",
            "study.sets = 0 is out of range; allowed: an integer, 1 <= sets <= 20",
        ),
        ('[study]\nsets = "four"\n', "study.sets = 'four' has the wrong type"),
        ("[study]\nsets = 2.5\n", "study.sets = 2.5 has the wrong type"),
        ("[learning]\nalpah = 0.3\n", "unknown key learning.alpah"),
        ("[lerning]\nalpha = 0.3\n", "unknown section [lerning]"),
        ('[study]\nset_seconds = { value = 600, unit = "min" }\n', "has unit 'min'; allowed: 's'"),
        (
            '[study]\nset_seconds = { value = 600, unit = "s", source = "guess" }\n',
            "has source 'guess'",
        ),
        ('[exploration]\nepsilon_rule = "printed"\n', "allowed: one of text, as_printed"),
        ('[learning]\ndecomposition = "yes"\n', "allowed: true or false"),
        ("[exploration]\nepsilon_floor = 0.6\n", "epsilon_floor = 0.6 is above epsilon_cap = 0.5"),
        ("[study\nsets = 1\n", "not valid TOML"),
    ],
)
def test_a_wrong_file_is_refused_with_file_key_and_allowed_range(tmp_path, body, needle):
    f = write(tmp_path, body)
    with pytest.raises(ProtocolError) as exc:
        load_protocol(f)
    msg = str(exc.value)
    assert needle in msg
    assert str(f) in msg and "\n" not in msg


def test_missing_file_names_the_shipped_protocols(tmp_path):
    with pytest.raises(ProtocolError, match="shipped protocols: .*quick.*thesis"):
        load_protocol(tmp_path / "nope.toml")


def test_overrides_are_validated_like_files():
    p = load_protocol("thesis")
    assert p.with_overrides({"lambda": "0", "decomposition": "false"}).lam == 0.0
    assert p.with_overrides({"learning.alpha": 0.5}).alpha == 0.5
    with pytest.raises(ProtocolError, match="alpha = 2.0 is out of range"):
        p.with_overrides({"alpha": "2.0"}, origin="--vary")
    with pytest.raises(ProtocolError, match="unknown key 'alhpa'"):
        p.with_overrides({"alhpa": 1})


def test_protocol_check_command_says_ok_or_one_line_and_exit_2(tmp_path):
    from typer.testing import CliRunner

    from colearn_cli.cli.main import app

    runner = CliRunner()
    ok = runner.invoke(app, ["protocol", "check", str(PROTOCOL_DIR / "quick.toml")])
    assert ok.exit_code == 0 and "ok (quick: 4 sets x 60 s" in ok.output
    bad = write(tmp_path, "[learning]\nalpha = 1.5\n")
    res = runner.invoke(app, ["protocol", "check", str(bad)])
    assert res.exit_code == 2 and "alpha = 1.5 is out of range" in res.output
    shown = runner.invoke(app, ["protocol", "show", "thesis"])
    assert shown.exit_code == 0 and "epsilon_rule" in shown.output
