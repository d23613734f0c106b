"""Tests of the README teaser figure (`symlib.teaser`, ``symlib teaser``), in quick mode."""

from symlib import cli
from symlib.teaser import make_teaser

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_quick_teaser_writes_a_png(tmp_path, svg_pyplot):
    import matplotlib

    out = make_teaser(out=tmp_path / "sub" / "teaser.png", quick=True, letters=("A", "H"),
                      noise=(0.0, 0.03))
    assert matplotlib.get_backend() == svg_pyplot
    assert out == tmp_path / "sub" / "teaser.png"
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_symlib_teaser_command(tmp_path, capsys, monkeypatch):
    import jax

    monkeypatch.setenv(cli.CACHE_ENV, str(tmp_path / "jax-cache"))
    before = jax.config.jax_compilation_cache_dir
    out = tmp_path / "teaser.png"
    assert cli.main(["teaser", "--quick", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    assert f"wrote teaser: {out}" in capsys.readouterr().out
    jax.config.update("jax_compilation_cache_dir", before)
