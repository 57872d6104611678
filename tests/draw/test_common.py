import os
import struct
import sys
import time

import pytest
from importguard import no_import, no_pyplot, pyplot_imports
from matplotlib.figure import Figure

from cnnav.draw.arena import ARENA_DPI, arena_figure, save_arena_png
from cnnav.draw.common import draw_shared, save_png

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) [px] from the IHDR chunk, which must come first."""
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_no_cnnav_module_imports_pyplot(repo):
    """Static: cnnav's own code (its drawing imports matplotlib.figure and the Agg backend
    only); at run time, the figures' tests draw inside :func:`importguard.no_pyplot`."""
    snippet = (
        "import matplotlib.pyplot as plt\n"
        "from matplotlib import pyplot\n"
        "def f():\n    import pylab\n"
        "g = importlib.import_module('matplotlib.pyplot')\n"
        "import matplotlib.figure\nfrom matplotlib import colors\n"
        "'no pyplot here'\n"
    )
    assert pyplot_imports(snippet) == [1, 2, 4, 5]  # the scan sees each form
    found = {
        str(f.relative_to(repo)): lines
        for f in sorted((repo / "cnnav").rglob("*.py"))
        if (lines := pyplot_imports(f.read_text()))
    }
    assert found == {}


def test_the_guard_fails_a_test_that_imports_pyplot_even_if_it_swallows_the_error():
    with pytest.raises(ImportError, match="matplotlib.pyplot: not to be imported here"):
        with no_pyplot():
            import matplotlib.pyplot  # noqa: F401
    with pytest.raises(AssertionError, match=r"imported \['matplotlib.pyplot'\]"):
        with no_pyplot():
            try:
                from matplotlib import pyplot  # noqa: F401
            except ImportError:
                pass
    import matplotlib

    with no_pyplot():  # nor is a copy imported before reachable
        assert "pyplot" not in vars(matplotlib) and "matplotlib.pyplot" not in sys.modules
    import cnnav.draw.common as common

    with pytest.raises(AssertionError, match=r"imported \['cnnav.draw'\]"):
        with no_import("cnnav.draw"):  # a package: its modules too, given back afterwards
            assert "cnnav.draw" not in sys.modules and "cnnav.draw.common" not in sys.modules
            assert "draw" not in vars(sys.modules["cnnav"])
            with pytest.raises(ImportError, match="cnnav.draw: not to be imported here"):
                import cnnav.draw.learning  # noqa: F401
    assert sys.modules["cnnav.draw.common"] is common and sys.modules["cnnav"].draw.common is common


def test_save_png_writes_a_png_atomically_at_the_given_dpi(tmp_path):
    fig = Figure(figsize=(4, 2))
    fig.subplots().plot([0, 1], [1, 0])
    path = tmp_path / "fig.png"
    path.write_bytes(b"old contents")
    assert save_png(fig, path, dpi=50, bbox_inches=None) == path
    assert png_size(path.read_bytes()) == (200, 100)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]  # no temporary file left
    save_png(fig, path, dpi=100, bbox_inches=None)
    assert png_size(path.read_bytes()) == (400, 200)


def test_save_png_crops_tight_by_default(tmp_path):
    fig = Figure(figsize=(4, 2))
    fig.subplots().plot([0, 1], [1, 0])
    width, height = png_size(save_png(fig, tmp_path / "tight.png", dpi=100).read_bytes())
    assert 0 < width < 400 and 0 < height < 200  # the empty margins are cut away


def test_arena_png_keeps_its_own_dpi_and_size(config, three_rooms, tmp_path):
    w_in, h_in = arena_figure(config, three_rooms).get_size_inches()
    with no_pyplot():
        data = save_arena_png(config, three_rooms, tmp_path / "arena.png").read_bytes()
    assert png_size(data) == (int(w_in * ARENA_DPI), int(h_in * ARENA_DPI))  # not cropped
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arena.png"]


def _writes_pid(path):
    def draw():
        path.write_text(str(os.getpid()))
        return path

    return path, draw


def test_draw_shared_splits_the_tasks_with_forked_processes_in_order(tmp_path):
    tasks = [_writes_pid(tmp_path / f"{k}.txt") for k in range(5)]
    assert draw_shared(tasks, processes=2) == [p for p, _ in tasks]
    pids = [int(p.read_text()) for p, _ in tasks]
    # every other task here, the rest in one forked process (gone now: waited for)
    assert pids[0::2] == [os.getpid()] * 3
    assert len(set(pids[1::2])) == 1 and pids[1] != os.getpid()
    with pytest.raises(ChildProcessError):
        os.waitpid(pids[1], os.WNOHANG)
    # one process: all here, in order
    assert draw_shared(tasks, processes=1) == [p for p, _ in tasks]
    assert {int(p.read_text()) for p, _ in tasks} == {os.getpid()}


def test_draw_shared_raises_a_forked_process_error_with_its_traceback(tmp_path):
    def fails():
        raise ValueError("no such colour")

    tasks = [_writes_pid(tmp_path / "a.txt"), (tmp_path / "b.png", fails)]
    with pytest.raises(RuntimeError, match=r"(?s)forked process failed.*ValueError: no such colour"):
        draw_shared(tasks, processes=2)
    assert int((tmp_path / "a.txt").read_text()) == os.getpid()  # this process's share done


def test_draw_shared_stops_the_forked_process_on_an_error_here(tmp_path):
    marker = tmp_path / "slow.txt"

    def slow():
        time.sleep(30)
        marker.write_text("drawn")

    def fails():
        raise KeyboardInterrupt  # e.g. Ctrl-C while this process draws its share

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        draw_shared([(tmp_path / "x.png", fails), (marker, slow)], processes=2)
    assert time.monotonic() - t0 < 10 and not marker.exists()  # killed, not waited for
