"""A mistyped parameter, study or choice is one line with the likely name (exit 2), not argparse's listing."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("argv,line", [
    (["frf", "--set", "damping=0.05"], "damping = 0.05 is invalid: unknown parameter (did you mean zeta?)"),
    (["frf", "--set", "stiffness ratio=2"], "(did you mean r_k?)"),
    (["frf", "--set", "zetta=0.05"], "(did you mean zeta?)"),
    (["study", "fig8"], "hbm-core study: study = 'fig8' is invalid: must be one of fig3, fig4, fig5, fig6, fig7, all"),
    (["study", "Fig5"], "(did you mean fig5?)"),
    (["frf", "--aft", "exakt"], "--aft = 'exakt' is invalid: must be one of exact, uniform (did you mean exact?)"),
])
def test_mistyped_names_get_one_line_with_the_likely_one(tmp_path, capsys, argv, line):
    from hbm_core.cli import main
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert line in err and len(err.strip().splitlines()) == 1, err
    assert "invalid choice" not in err
    if argv[-1] == "fig8":
        assert "did you mean" not in err  # fig3 is no likelier than any other
