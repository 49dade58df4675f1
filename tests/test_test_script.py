"""The test command always finishes: it waits for apt, installs chromium only when missing, has a quick
subset, and no test depends on the machine's load."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = (ROOT / "scripts" / "test.sh").read_text()


def _quick_files() -> list[str]:
    block = re.search(r"QUICK_TESTS=\((.*?)\)", SCRIPT, re.S)
    assert block, "scripts/test.sh lists its quick subset in QUICK_TESTS=( ... )"
    return block.group(1).split()


def test_every_apt_call_waits_for_the_dpkg_lock_and_only_when_chromium_is_missing():
    calls = [line for line in SCRIPT.splitlines() if "apt-get" in line and not line.lstrip().startswith("#")]
    assert calls, "scripts/test.sh installs chromium with apt-get"
    assert 'APT=(apt-get -o DPkg::Lock::Timeout=600)' in SCRIPT
    assert all("apt-get" not in line or "APT=(" in line for line in calls)  # every call goes through APT
    guarded = SCRIPT[SCRIPT.index("if ! command -v chromium"):]
    assert guarded.index('"${APT[@]}" install') < guarded.index("\nfi")


def test_the_quick_subset_exists_needs_no_browser_and_ci_runs_the_whole_suite():
    files = _quick_files()
    assert len(files) >= 5
    for name in files:
        path = ROOT / name
        assert path.is_file(), name
        assert "from browser import" not in path.read_text() and "subprocess" not in name
    ci = (ROOT / ".ci" / "run").read_text()
    assert re.search(r"^bash scripts/test\.sh\s*$", ci, re.M) and "--quick" not in ci
    readme = (ROOT / "README.md").read_text()
    assert "bash scripts/test.sh            # the whole suite" in readme
    assert "bash scripts/test.sh --quick" in readme


def test_no_test_asserts_a_wall_clock_time():
    """A busy machine makes tests slower, never wrong: nothing asserts an upper bound on elapsed time."""
    clock = re.compile(r"(perf_counter|monotonic|time\.time)\(\)")
    bad = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        for k, line in enumerate(path.read_text().splitlines(), start=1):
            code = line.split("#")[0]
            if code.strip().startswith("assert") and clock.search(code) and "< deadline" not in code:
                bad.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
            if re.search(r"assert .*(<=?)\s*[0-9.]+\s*\*\s*\w+\[\"wall\"\]", code):
                bad.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not bad, "wall-clock assertions:\n" + "\n".join(bad)


def test_browser_tests_wait_generously():
    browser = (ROOT / "tests" / "browser.py").read_text()
    timeout = float(re.search(r"^BROWSER_TIMEOUT = ([0-9.]+)", browser, re.M).group(1))
    assert timeout >= 120
    for path in (ROOT / "tests").glob("test_viewer*.py"):
        for line in path.read_text().splitlines():
            match = re.search(r"wait_for\(.*timeout=([0-9.]+)\)", line)
            assert match is None or float(match.group(1)) >= 60, f"{path.name}: {line.strip()}"
