"""The small station-keeping scenario the CLI, reliability and fuzz tests start from.

One builder instead of a copy per test file; tests edit the text with ``str.replace``,
so the layout below is part of its contract.
"""

from __future__ import annotations


def station_keeping_text(duration: float, *, name: str = "t", description: str | None = None,
                         initial: str | None = "[1.0, 0.0, 2.0]") -> str:
    """BlueROV2 Heavy (the default vehicle) holding (0, 0, 2) m with the default gains."""
    desc = f'description = "{description}"\n' if description is not None else ""
    init = f"[initial]\nposition = {initial}\n" if initial is not None else ""
    return (f'[scenario]\nname = "{name}"\n{desc}[trajectory]\ntype = "station_keeping"\n'
            f"position = [0.0, 0.0, 2.0]\n[controller]\nK = [1.0, 1.5, 2.0]\nL_nu = 30.0\nL_omega = 1.5\n"
            f"N = 15.0\n{init}[simulation]\nduration = {duration}\n")


def study_head(name: str, runs: int, seed: int, chunk_size: int, *, controller: str = "") -> str:
    """The ``[study]`` table and the ``[base]`` of a small station-keeping study (ideal
    actuation follows the caller's ``[base.simulation]``): the tests append the
    simulation, the ``[[vary]]`` entries and ``[saddles]``. ``controller`` is added to
    ``[base.controller]`` (e.g. ``type = "euler_pid"``)."""
    return (f'[study]\nname = "{name}"\nruns = {runs}\nseed = {seed}\nchunk_size = {chunk_size}\n\n'
            f'[base.scenario]\nname = "{name}_base"\n\n'
            f'[base.trajectory]\ntype = "station_keeping"\nposition = [0.0, 0.0, 3.0]\n\n'
            f"[base.controller]\nK = [1.0, 1.5, 2.0]\nL_nu = 30.0\nL_omega = 1.5\nN = 15.0\n{controller}\n\n"
            f'[base.initial]\nframe = "reference"\n\n')


def bundled_error(name: str, edits: dict[str, str]) -> str:
    """The ConfigError message of the bundled scenario ``name`` with each ``old -> new`` of
    ``edits`` applied (each ``old`` must be in the file), built as ``auvtrack run`` builds it."""
    from pathlib import Path

    import pytest

    import auvtrack
    from auvtrack.errors import ConfigError
    from auvtrack.sim.scenario import build_run, parse_scenario

    folder = Path(auvtrack.__file__).parent / "scenarios"
    text = (folder / f"{name}.toml").read_text()
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new)
    with pytest.raises(ConfigError) as info:
        build_run(parse_scenario(text, f"{name}.toml", folder=folder))
    return str(info.value)
