"""Progress on stderr: a bar on a terminal; redirected, one line per tenth or nothing."""
import io

from tqdm import tqdm

from crane_cosim.progress import TenthLines, progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_redirected_progress_is_one_line_per_tenth():
    log = io.StringIO()
    with progress(42, "chart", "point", stream=log, delay=0.0) as bar:
        for _ in range(42):
            bar.update(1)
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and len(lines) == 10
    assert lines[0] == "chart: 10 % (5 of 42 points)" and lines[-1] == "chart: 100 % (42 of 42 points)"


def test_short_work_and_no_progress_print_nothing():
    log = io.StringIO()
    bar = progress(10, "animate", "frame", stream=log)           # done within the 1 s delay
    bar.update(10)
    bar.close()
    quiet = progress(10, "animate", "frame", enabled=False, stream=log, delay=0.0)
    quiet.update(10)
    assert log.getvalue() == "" and quiet.n == 10


def test_on_a_terminal_it_is_a_tqdm_bar():
    bar = progress(5, "run", stream=Terminal())
    assert isinstance(bar, tqdm) and not isinstance(bar, TenthLines)
    bar.close()
