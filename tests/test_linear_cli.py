"""`acausal linearize` and `acausal bode`."""

from pathlib import Path

from acausal.cli import main

DRIVEN = f"{Path(__file__).with_name('test_linear.py')}:driven_oscillator"


def test_linearize_prints_poles_modes_and_transfer_function(capsys):
    assert main(["linearize", "library.examples.textbook:damped_oscillator"]) == 0
    out = capsys.readouterr().out
    assert "-2-6j" in out and "-2+6j" in out
    assert "6.32456 rad/s" in out and "zeta = 0.316228" in out   # sqrt(40), 2/sqrt(40)
    assert main(["linearize", DRIVEN, "--inputs", "f", "--outputs", "x"]) == 0
    assert "x/f = (10) / (1 s^2 + 4 s + 40)" in capsys.readouterr().out


def test_linearize_names_a_bad_output(capsys):
    assert main(["linearize", DRIVEN, "--outputs", "nosuch"]) == 1
    assert "'nosuch'" in capsys.readouterr().err


def test_bode_writes_the_plot(tmp_path, capsys):
    out = tmp_path / "plots" / "bode.png"
    assert main(["bode", DRIVEN, "--inputs", "f", "--outputs", "x", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
    assert main(["bode", "library.examples.textbook:damped_oscillator"]) == 2
