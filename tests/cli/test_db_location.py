"""Where the database is: --db, else $COLEARN_DB, else ./colearn.db."""

from __future__ import annotations

from typer.testing import CliRunner

from colearn_cli.cli.main import app

runner = CliRunner()
ARGS = ["simulate", "--quiet", "--protocol", "quick", "--participants", "1", "--profile", "puller"]


def test_default_file_is_colearn_db_in_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("COLEARN_DB", raising=False)
    assert runner.invoke(app, ARGS).exit_code == 0
    assert (tmp_path / "colearn.db").exists()


def test_environment_variable_overrides_the_default(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLEARN_DB", str(tmp_path / "env.db"))
    assert runner.invoke(app, ARGS).exit_code == 0
    assert (tmp_path / "env.db").exists() and not (tmp_path / "colearn.db").exists()


def test_db_option_overrides_the_environment(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLEARN_DB", str(tmp_path / "env.db"))
    assert runner.invoke(app, [*ARGS, "--db", str(tmp_path / "opt.db")]).exit_code == 0
    assert (tmp_path / "opt.db").exists() and not (tmp_path / "env.db").exists()


def test_a_simulated_study_writes_its_file_with_synchronous_normal(tmp_path, monkeypatch):
    # as sweeps and power runs: a commit does not wait for the disk (a power cut can lose the
    # last simulated participants, whom the same command re-creates from their seed)
    import colearn_cli.store as store_module

    seen: list[int] = []

    class Recording(store_module.Store):
        def close(self) -> None:
            seen.append(self.conn.execute("PRAGMA synchronous").fetchone()[0])
            super().close()

    monkeypatch.setattr(store_module, "Store", Recording)
    assert runner.invoke(app, [*ARGS, "--db", str(tmp_path / "sim.db")]).exit_code == 0
    assert seen == [1]  # NORMAL (FULL is 2, a live run's)
