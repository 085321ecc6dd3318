"""Shared test set-up."""
import pytest


@pytest.fixture(autouse=True)
def _sb3_logdir(tmp_path, monkeypatch):
    """SB3 models built without a tensorboard folder make their logger's folder under the
    system temp dir (``SB3-<date>``) and leave it there; the tests keep it in their own tmp_path."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path / "sb3"))
