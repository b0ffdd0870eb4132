"""Every measured number of README.md and docs/*.md comes from a committed command (issue 15).

Two ways a number is traced here:

(a) **quoted from a committed results file.** The convention: a paragraph (a block of text
    between blank lines or a list item; fenced and indented code left out) that quotes a
    benchmark names its results file(s) in it, as ``benchmarks/results/<file>`` (``*`` in the
    name stands for any characters: ``benchmarks/results/reader_*.md``; ``<file>@<commit>``
    for a run committed earlier, read with ``git show``). A table row belongs to the files it
    names itself and to those of the paragraph just before its table. Every number of such a
    paragraph or row must occur in one of its files as printed there: the file's value
    rounded to the doc's digits (1.32 matches 1.3214), ``71k`` is 71000 to the nearest
    thousand, ``4 %`` also matches a file's 0.040, a number with a unit also the file's value
    in another SI prefix (0.32 s matches 324 ms). Numbers in code spans are left out (options,
    commands), as are references (``Eq (11)``, ``Fig 12``, ``issue 13``, ``T1-T14``, years of
    citations, file names). Numbers of such a paragraph that are no results of its file (inputs
    of the run, targets, a formula, a value a named test measures) are listed per doc in
    ``NOT_RESULTS`` as the doc's exact snippet; a snippet no longer in its doc fails.

    The values are read from the results file, so a benchmark re-run (tracking_speed,
    simulator_work_precision, ...) committed without the docs updated fails here, and one
    committed with them passes without this file changing.

(b) **a value the code gives** (the simulator's deterministic results, defaults of the
    settings, sizes of sources): ``COMPUTED`` holds the doc's phrase with ``{}`` for its
    numbers and the code that gives them, formatted as the doc prints them.

The accuracy tables (tracker, camera, whole chain against the synthetic camera's truth) are
quoted from ``benchmarks/accuracy.py``'s files (``benchmarks/results/accuracy_<part>.md``: the
accuracy tests' measurements on the tests' own drops) and the sample_videos results from
``benchmarks/sample_videos.py``'s, under (a). Left named with their test or source only: a few
values a named test measures (listed in ``NOT_RESULTS``), and numbers checked by hand on real
recordings without a licence (../shared/realdata sets whose SOURCE.txt gives none), which are
said to be so beside the command that gives them and are never committed results.
``test_every_named_benchmark_and_test_exists`` checks that the benchmarks and tests the docs
name exist.
"""

from __future__ import annotations

import fnmatch
import functools
import json
import math
import re
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DOC_PATHS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

# --- reading a doc ------------------------------------------------------------------------

#: a results file named in a doc (``*`` allowed in the name; ``@<commit>``: as committed there)
_RESULT_REF = re.compile(r"benchmarks/results/([A-Za-z0-9_*.]+?(?:@[0-9a-f]{7,40})?)(?=[`\s),;:]|\.?$|\.\s)")
_FENCE = re.compile(r"^\s*(```|~~~)")
_CODE_SPAN = re.compile(r"`[^`]*`")
#: references, not values
_REFERENCES = [
    re.compile(p) for p in (
        r"\bEqs? ?\(?\d+[a-z]?\)?(?:\s*[-–,/]\s*\(?\d+\)?)*",
        r"\bFigs? ?\d+[a-z]?(?:\s*[-–,/]\s*\d+)*",
        r"\b[Ii]ssues? \d+",
        r"\b[Ss]ections? \d+",
        r"\b[Ss]tep \d+",
        r"\bTable \d+",
        r"\bT\d+[a-z]?(?:-T\d+)?\b",
        r"\bS\d\b",
        r"\bMovie \d+",
        r"(?:et al\.|&\s*\w+|\w+,)\s*\(?(?:19|20)\d\d\b(?:/(?:19|20)?\d\d)?",  # citation years
        r"[\w.*-]*[A-Za-z][\w.*-]*/[\w./*-]*",                    # paths and units (m/s, um/px)
        r"\b[\w./*-]*\.(?:py|md|csv|json|png|txt|toml|avi|mraw|tif)\b",   # file names
        r"\b\w*_\w*\b",                                          # identifiers (e_n, h_st, x_1)
    )
]
#: a number as printed: 1.32, 1e-4, 2.5e-07, 10,000, 71k, 8.1x
_NUMBER = re.compile(
    r"(?<![\w.])(?P<num>\d{1,3}(?:,\d{3})+(?![\d.])|\d+(?:\.\d+)?(?:[eE][-+]?\d+)?|\.\d+)"
    r"(?P<suffix>k\b)?(?P<unit>\s?%)?(?P<si>\s?(?:[kMG]B|[mµu]?s|[mµun]m|kfps|kHz)\b)?")
#: results files whose text holds numbers
_TEXT_SUFFIXES = (".md", ".csv", ".json")


@dataclass(frozen=True)
class Number:
    text: str          # as printed in the doc
    value: float       # its value (k applied)
    half_ulp: float    # half a unit of its last printed digit
    percent: bool      # followed by %
    prefixed: bool     # followed by a unit with an SI prefix (mm, ms, MB...): a file may hold
                       # it in another prefix (0.32 s is 324 ms)


@dataclass(frozen=True)
class Unit:
    """A paragraph or a table row: what one results-file citation covers."""

    doc: str
    line: int          # 1-based line of its first line in the doc
    text: str
    sources: tuple[str, ...]


def _half_ulp(num: str) -> float:
    mantissa, _, exponent = num.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** int(exponent or 0)


def numbers(text: str) -> list[Number]:
    """The numbers of a piece of doc text (code spans and references left out)."""
    text = _CODE_SPAN.sub(" ", text)
    for pattern in _REFERENCES:
        text = pattern.sub(" ", text)
    found = []
    for m in _NUMBER.finditer(text):
        num = m["num"].replace(",", "")
        value, half = float(num), _half_ulp(num)
        if m["suffix"]:
            value, half = value * 1e3, half * 1e3
        found.append(Number(m.group(0).strip(), value, half, bool(m["unit"]), bool(m["si"])))
    return found


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                              timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout if done.returncode == 0 else None


def _file_text(name: str) -> str:
    """A results file's text, now or (``name@commit``) as committed there."""
    name, _, commit = name.partition("@")
    if not commit:
        return (RESULTS / name).read_text()
    text = _git("show", f"{commit}:benchmarks/results/{name}")
    if text is None:
        pytest.skip(f"benchmarks/results/{name}@{commit}: no git history here (a shallow clone?)")
    return text


@functools.cache
def _file_values(name: str) -> list[float]:
    return [float(m["num"].replace(",", "")) for m in _NUMBER.finditer(_file_text(name))]


def occurs(number: Number, values: list[float]) -> bool:
    """The doc's number is one of the file's values as rounded to the doc's digits."""
    tol = number.half_ulp * (1 + 1e-9) + 1e-12 * abs(number.value)
    candidates = [abs(v) for v in values]
    if number.percent:
        candidates += [100 * abs(v) for v in values]
    if number.prefixed:
        candidates += [abs(v) * 1000.0 ** k for v in values for k in (-3, -2, -1, 1, 2, 3)]
    return any(abs(c - number.value) <= tol for c in candidates)


def _blocks(lines: list[str]) -> list[tuple[int, list[str]]]:
    """Blocks of prose between blank lines; fenced and indented code dropped."""
    blocks, current, start, fenced = [], [], 0, False
    for i, line in enumerate(lines):
        if _FENCE.match(line):
            fenced = not fenced
            if current:
                blocks.append((start, current))
            current = []
            continue
        if fenced or (line.startswith("    ") and not current and not line.lstrip().startswith(("*", "-"))):
            continue
        if not line.strip():
            if current:
                blocks.append((start, current))
            current = []
            continue
        if current and re.match(r"^\s{0,3}(?:[*-]|\d+\.)\s", line):
            blocks.append((start, current))        # a list item is a paragraph of its own
            current = []
        if not current:
            start = i
        current.append(line)
    if current:
        blocks.append((start, current))
    return blocks


def _sources(text: str) -> tuple[str, ...]:
    return tuple(dict.fromkeys(m.group(1).rstrip(".") for m in _RESULT_REF.finditer(text)))


def units(path: Path) -> list[Unit]:
    """The paragraphs and table rows of a doc that name a results file."""
    doc = str(path.relative_to(ROOT))
    found: list[Unit] = []
    previous: tuple[str, ...] = ()
    for start, block in _blocks(path.read_text().splitlines()):
        if block[0].lstrip().startswith("|"):
            for k, row in enumerate(block):
                if re.match(r"^\s*\|[\s|:-]+\|\s*$", row):
                    continue
                sources = tuple(dict.fromkeys(previous + _sources(row)))
                if sources:
                    found.append(Unit(doc, start + k + 1, row, sources))
            continue
        text = "\n".join(block)
        previous = _sources(text)
        if block[0].lstrip().startswith("#"):
            previous = ()
            continue
        if previous:
            found.append(Unit(doc, start + 1, text, previous))
    return found


def resolve(source: str) -> list[str]:
    """File names under benchmarks/results/ (``name@commit`` for a committed version) that a
    cited name stands for; only files with text (a PNG holds no numbers to check)."""
    name, _, commit = source.partition("@")
    if commit:
        listing = _git("ls-tree", "--name-only", commit, "benchmarks/results/")
        if listing is None:
            return [source]         # checked (or skipped) when the file is read
        names = [Path(line).name for line in listing.splitlines()]
    else:
        names = [p.name for p in RESULTS.iterdir()]
    pattern = name if Path(name).suffix else name + ".*"
    return sorted(n + (f"@{commit}" if commit else "") for n in names
                  if fnmatch.fnmatch(n, pattern) and Path(n).suffix in _TEXT_SUFFIXES)


def _squash(text: str) -> str:
    return " ".join(text.split())


# --- (a) numbers quoted from results files --------------------------------------------------

#: Per doc, snippets inside paragraphs that cite a results file whose numbers are not results
#: of that file: inputs of the run (sizes, counts, settings), targets, parameters, formulas,
#: and a few values a named test measures (its name beside them in the doc).
NOT_RESULTS: dict[str, list[str]] = {
    "README.md": [
        "36-case scene-variation matrix",                       # input of the robustness run
        "median 0.005, p95 0.015",                              # issue 5's targets
        "target 1.3",
        "Dormand-Prince 5(4)", "x^0.25",
        "CPython's limited API of 3.11",                        # a Python version
    ],
    "docs/camera.md": [
        "200 µm film",
        # the accuracy table's tolerances (asserted by tests/test_simulate/test_camera_*.py)
        "| 0.005 px |", "| 0.008 px |", "| 0.05 px |", "| 1e-6 relative |", "| 0.02 px |",
        "| 2e-4, 0.05 px, 0.03 px |", "| 0.1 px |", "| 10 % |", "| 15 % |",
        "| 0.9 +- 0.005 / < 0.93 / < 0.95 |", "| > 0.95 / < 0.6 |", "| 1 px |", "| 3.5 |",
        "(σ = 0.9 px blur, linear interpolation)",              # the camera's default blur
    ],
    "docs/compare.md": [
        "issue 5's 0.015", "At 4000 fps a drop has only about 45 frames",
        "(asserted <= 0.005 / 0.015 by",                        # the end-to-end test's bounds
        # what sample_videos holds (inputs of benchmarks/sample_videos.py)
        "(15 synthetic drops: dry, 200 and 500 µm at 4.5 mPa s, 200 µm at 20 and 50 mPa s;",
        "speeds spanning 10 % or more",                         # the report's rule for Fig 10
        # a test's own bounds and timing (tests/test_restitution/test_cmp_report.py)
        "report.html is ~60 kB and each gallery page ~50 kB",
        "checks < 200 kB and < 1 MB on 10,000 fake drops, in ~3 s",
    ],
    "docs/recordings.md": ["every 4th", "jumps of up to 32 frames"],
    "docs/restitution.md": [
        # the fit's settings (FitSettings) in the gravity check, issue 5's targets, the test's sizes
        "NaN below 4 frames", "more than 4 sigma and 25 % of g", "fps^2",
        "(median <= 0.005, 95th percentile <= 0.015, v within 0.5 %,",
        "2 drops per condition by default, 20 per condition and the 50-drop paper case",
        "after the 0.75 ms skip",
    ],
    "docs/simulator.md": [
        "(4.5 mPa s, 2.36 m/s)",                                # inputs of the default sweep
        "on 9 equal steps",
        "t^2.25", "t^1.25",
        # measured by tests/test_simulate/test_sim_properties.py (400 random draws, seed 1)
        "worst residual over 400 random draws of the property-test range is 4.8e-7 E_kin",
        # Pitois' paper and the force law, not results
        "(2000, J. Colloid Interface Sci. 231, 26)", "(1 - 1/sqrt(1 + V/(πR*D²)))²",
        "(3/2)πηR²", "1/4 of Eq 9", "18 points up to D/R = 0.1", "at the paper's 4.5 mPa s",
    ],
    "docs/tracking.md": [
        # inputs of the two renderers of benchmarks/robustness.py
        "47 drops at 2000-10000 fps, 0.5-4.5 m/s, 10-40 um/px, granule radius 20-80 px",
        "some 10-25 % darker than the backlight",
        "36 cases x 2 drops: border entry, late entry, 1000-20000 fps, 0.3-5 m/s, 5-50 um/px, "
        "radius 10-150 px, contrast down to 10 %",
        "8/12/16-bit, odd frame sizes, a 3 px wall",
        "the frame rules at 1000, 12000 and 50000 fps",
        "target | measured", "| <= 1.3 |", "| < 1 |", "| > 4000 |",
        # the accuracy table: the camera's inputs, the targets, the ball's SOURCE.txt
        "1 % flicker", "(6 films x 6 seeds of the paper's model", "one simulated 200 um drop",
        "| <= 0.1 px |", "| <= 0.3 px |", "+-0.5 frame", "| within 1 px |", "| 0.3 % |",
        "displacement scatter <= 0.02 px", "neck width while > 3 px",
        "(SOURCE.txt: 126-127 by bounding box)",
        "60-96 points", "a 91 px diameter",
        # tests/test_tracking/test_trk_native.py's tolerances
        "edge points and fits to 1e-9 px", "whole tracks of four drop kinds to 1e-8 px",
    ],
}



def _doc_text(doc: str) -> str:
    return (ROOT / doc).read_text()


def _unchecked(doc: str) -> list[str]:
    """Snippets of a doc left out of the results-file check: inputs, and what (b) recomputes."""
    text = _squash(_doc_text(doc))
    computed = [m.group(0) for c in COMPUTED if c.doc == doc for m in c.pattern().finditer(text)]
    return computed + NOT_RESULTS.get(doc, [])


def unit_failures(unit: Unit, skip: list[str]) -> list[str]:
    """Why a unit's numbers are not traced to its results files (empty: all are)."""
    problems, values, files = [], [], []
    for source in unit.sources:
        names = resolve(source)
        if not names and not (source.endswith(".png") and (RESULTS / source).is_file()):
            problems.append(f"{unit.doc}:{unit.line}: benchmarks/results/{source} names no "
                            "results file")
        for name in names:
            files.append(name)
            values += _file_values(name)
    if not files:
        return problems
    text = _squash(unit.text)
    for snippet in skip:
        text = text.replace(_squash(snippet), " ")
    lines = unit.text.splitlines()
    for number in numbers(text):
        if not occurs(number, values):
            # the line of the paragraph that holds it (its first line if split over two)
            k = next((i for i, line in enumerate(lines) if number.text.split()[0] in line), 0)
            problems.append(f"{unit.doc}:{unit.line + k}: {number.text!r} is not in "
                            f"{', '.join('benchmarks/results/' + f for f in files)}")
    return problems


@pytest.mark.parametrize("path", DOC_PATHS, ids=lambda p: p.name)
def test_numbers_of_a_paragraph_citing_a_results_file_are_in_that_file(path: Path) -> None:
    doc = str(path.relative_to(ROOT))
    skip = _unchecked(doc)
    problems = [p for unit in units(path) for p in unit_failures(unit, skip)]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("doc", sorted(NOT_RESULTS))
def test_every_listed_input_is_still_in_its_doc(doc: str) -> None:
    text = _squash(_doc_text(doc))
    gone = [s for s in NOT_RESULTS[doc] if _squash(s) not in text]
    assert not gone, f"{doc}: no longer holds {gone} (drop them from NOT_RESULTS)"


_NAMED_FILE = re.compile(r"(?<![\w/.])((?:benchmarks|tests)/[\w/*.-]+\.py)")


@pytest.mark.parametrize("path", DOC_PATHS, ids=lambda p: p.name)
def test_every_named_benchmark_and_test_exists(path: Path) -> None:
    # the command beside a number must be committed: a renamed script fails here
    missing = sorted({m.group(1) for m in _NAMED_FILE.finditer(path.read_text())
                      if not list(ROOT.glob(m.group(1)))})
    assert not missing, f"{path.name} names {missing}, not in the repository"


def test_the_check_fails_on_a_number_not_in_the_file() -> None:
    # a probe on the convention itself: the AVI row of docs/tracking.md's speed table, once
    # as it is and once with its ratio changed in the last digit
    row = next(u for u in units(ROOT / "docs" / "tracking.md")
               if "MJPEG AVI, every frame analysed" in u.text)
    skip = NOT_RESULTS["docs/tracking.md"]
    assert unit_failures(row, skip) == []
    ratio = next(n for n in numbers(row.text) if "." in n.text and n.text != "1.5")
    bumped = f"{ratio.text[:-1]}{(int(ratio.text[-1]) + 5) % 10}"
    changed = Unit(row.doc, row.line, row.text.replace(ratio.text, bumped, 1), row.sources)
    failures = unit_failures(changed, skip)
    assert len(failures) == 1 and repr(bumped) in failures[0] and "tracking_speed" in failures[0]
    # a results file that does not exist is named as such
    ghost = Unit(row.doc, row.line, row.text, ("no_such_benchmark.md",))
    assert "names no results file" in unit_failures(ghost, skip)[0]


def test_rounding_units_and_suffixes_as_printed() -> None:
    values = [1.3214, 70863.0, 0.0404, 324.4, 0.00435]
    found = {n.text: occurs(n, values) for n in numbers(
        "1.32 1.33 71k 72k 4.0 % 4 % 5 % 0.32 s 0.33 s 0.0044 0.0043 `1.33` Eq (11) Fig 12 et al. 2009")}
    assert found == {"1.32": True, "1.33": False, "71k": True, "72k": False, "4.0 %": True,
                     "4 %": True, "5 %": False, "0.32 s": True, "0.33 s": False,
                     "0.0044": True, "0.0043": True}



# --- (b) values the code gives ----------------------------------------------------------------

_NUM_RE = r"(\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?)"


@dataclass(frozen=True)
class Computed:
    """A doc's phrase with numbers (``{}`` in ``template``) and what the code gives for them.

    ``values`` returns the numbers formatted as the doc prints them; the doc keeps its own
    copy, so a change of the code (or of the doc) that the other does not follow fails.
    """

    doc: str
    template: str
    values: Callable[[], list[str]]

    def pattern(self) -> re.Pattern[str]:
        def words(part: str) -> str:
            inner = r"\s+".join(re.escape(w) for w in part.split())
            lead = r"\s+" if part[:1].isspace() else ""
            trail = r"\s+" if part[-1:].isspace() and part.strip() else ""
            return lead + inner + trail
        return re.compile(_NUM_RE.join(words(part) for part in self.template.split("{}")))

    @property
    def id(self) -> str:
        return f"{Path(self.doc).name}: {self.template[:50]}"


@functools.cache
def _base():
    from simulate.params import ImpactParams
    return ImpactParams.paper_default()


@functools.cache
def _impact(**changes):
    from simulate.integrate import simulate_impact
    return simulate_impact(_base().replace(**changes))


@functools.cache
def _docs_numbers() -> dict:
    return json.loads((RESULTS / "simulator_docs_numbers.json").read_text())


def _e(fmt: str, **changes) -> str:
    return format(_impact(**changes).e_n, fmt)


_T5_OFF = frozenset({"gravity", "buoyancy", "surface_tension", "drag", "capillary_pressure",
                     "liquid_gravity", "bridge_viscous"})


def _t5(h0: float, h_r: float) -> str:
    return _e(".6f", layer_thickness_m=h0, lubrication_cutoff_m=h_r, end_rule="zero_overlap",
              gravity_m_s2=0.0, disabled_forces=_T5_OFF)


def _t4() -> list[str]:
    r = _impact(layer_thickness_m=0.0, damping_alpha=0.0, gravity_m_s2=0.0)
    m, k, v = r.params.granule.mass_kg, r.params.contact.stiffness_n_m1_5, r.params.impact_velocity_m_s
    overlap = (5.0 * m * v * v / (4.0 * k)) ** 0.4
    contact = r.t_wall_release_s - r.t_wall_contact_s
    # the doc prints "1 - a, -b rel., +c rel.": a signed difference the other way round
    # prints with its "-" and fails
    return [f"{overlap * 1e6:.4f}", _sci(1 - r.e_n, 0), _sci(1 - r.max_overlap_m / overlap, 0),
            _sci(contact / (2.943 * overlap / v) - 1, 0)]


def _groups() -> list[str]:
    from simulate.groups import dimensionless_groups
    g = dimensionless_groups(_base().replace(gravity_m_s2=9.81))
    return [f"{g['stokes']:.3f}", f"{g['reynolds']:.1f}", f"{g['drag_coefficient']:.4f}",
            f"{g['capillary_length_m'] * 1e3:.4f}", f"{g['weber']:.1f}", f"{g['capillary']:.4f}",
            f"{g['bond']:.4f}"]


def _t6() -> list[str]:
    from simulate.tsuji import dry_restitution
    p = _base()
    e_dry = dry_restitution(p.contact.damping_alpha, "zero_overlap")
    st_c = (1.0 + 1.0 / e_dry) * math.log(250e-6 / 2e-6)
    r = p.granule.radius_m
    eta_c = p.granule.mass_kg * p.impact_velocity_m_s / (6.0 * math.pi * r * r * st_c)
    return [f"{st_c:.2f}", f"{eta_c * 1e3:.1f}"]


def _rupture(rule: str, layer: float, **changes) -> str:
    from simulate.rupture import rule_rupture_height
    return f"{rule_rupture_height(_base().replace(layer_thickness_m=layer, rupture_rule=rule, **changes)) * 1e3:.2f}"


def _steps() -> list[str]:
    r = _impact()
    seg = {rec.spec.name: rec.run for rec in r.records}
    contact = sum(rec.run.nsteps for rec in r.records if rec.spec.phase == "contact")
    lub = seg["penetration_lubricated"]
    return [str(r.nsteps), str(contact), str(lub.nsteps), str(lub.nrejected)]


def _bridge_share() -> list[str]:
    r = _impact()
    bridge = sum(-w for (phase, _), w in r.work_j.items() if phase == "bridge")
    return [f"{bridge * 1e6:.2f}", f"{r.kinetic_impact_j * 1e6:.1f}"]


def _dry_sample_scatter() -> list[str]:
    es = [json.loads(f.read_text())["e_n"]
          for f in sorted((ROOT / "sample_videos" / "dry_v2.36").glob("*.truth.json"))]
    mean = sum(es) / len(es)
    sd = math.sqrt(sum((e - mean) ** 2 for e in es) / (len(es) - 1))
    return [f"{mean:.3f}", f"{sd:.3f}", str(len(es))]


def _instants(velocity: float, exposure_s: float) -> str:
    """Exposure instants the camera spreads over a shutter time: path / blur step, rounded up."""
    from simulate.camera import CameraSettings
    c = CameraSettings()
    path_px = velocity * exposure_s / (c.mm_per_px * 1e-3)
    return str(math.ceil(path_px / c.blur_step_px))


def _lines_about(path: str) -> str:
    n = len((ROOT / path).read_text().splitlines())
    return str(n)


def _matrix() -> list[str]:
    from simulate.camera.matrix import COMBINATIONS, NUISANCES
    return [str(len(NUISANCES)), str(len(NUISANCES) + len(COMBINATIONS))]


def _scale_5um() -> list[str]:
    from simulate.camera.matrix import matrix_cases
    case = next(matrix_cases(["scale_5um"]))
    radius = case.params.granule.diameter_m / 2 / (case.camera.mm_per_px * 1e-3)
    return [str(case.camera.cols), str(case.camera.rows), f"{radius:.0f}", f"{case.camera.fps:.0f}"]


def _student_t() -> list[str]:
    from scipy import stats
    return [f"{stats.t.ppf(0.8413447460685429, n - 2):.2f}" for n in (3, 5, 20)]


def _fit_settings():
    from restitution.drop.fit import FitSettings
    return FitSettings()


def _track_settings():
    from tracking.track import TrackSettings
    return TrackSettings()


def _after_rupture_s() -> float:
    from tracking.track import AFTER_RUPTURE_S
    return AFTER_RUPTURE_S


def _camera():
    from simulate.camera import CameraSettings
    return CameraSettings()


def _scatter():
    from simulate.camera import DropScatter
    return DropScatter()


def _g(x: float) -> str:
    return f"{x:g}"


def _sci(x: float, digits: int) -> str:
    """As the docs print small numbers: 4.7941e-4, 1e-9 (no zero-padded exponent)."""
    mantissa, _, exponent = f"{x:.{digits}e}".partition("e")
    return f"{mantissa}e{int(exponent)}"


COMPUTED: list[Computed] = [
    # the simulator (deterministic: the same code gives the same floats)
    Computed("README.md", "alpha_d {} -> e_n {}",
             lambda: [_g(_base().contact.damping_alpha), _e(".5f", layer_thickness_m=0.0, gravity_m_s2=0.0)]),
    Computed("README.md", "dry reference, e_n {}", lambda: [_e(".3f", layer_thickness_m=0.0)]),
    Computed("docs/simulator.md", "dry reference, e_n {}", lambda: [_e(".3f", layer_thickness_m=0.0)]),
    Computed("docs/simulator.md", "r.t_wall_contact_s, r.t_rupture_s # {} ms, {} ms",
             lambda: [f"{_docs_numbers()['default_t_wall_contact_s'] * 1e3:.4f}",
                      f"{_docs_numbers()['default_t_rupture_s'] * 1e3:.3f}"]),
    Computed("docs/simulator.md", "sticking_thickness(p.replace(viscosity_pa_s=30e-3)) # {} µm",
             lambda: [f"{_docs_numbers()['sticking_thickness_m']['30.0'] * 1e6:.1f}"]),
    Computed("docs/simulator.md", "at all four (spread < 1e-9)",
             lambda: [] if max(_t1b()) - min(_t1b()) < 1e-9 else [f"spread {max(_t1b()) - min(_t1b()):.1e}"]),
    Computed("docs/simulator.md", "| {} at all four",
             lambda: [_e(".8f", layer_thickness_m=0.0, gravity_m_s2=0.0)]),
    Computed("docs/simulator.md", "| same with gravity | ± 1e-4 | {} / {} / {} / {} |",
             lambda: [_e(".6f", layer_thickness_m=0.0, impact_velocity_m_s=v) for v in (0.5, 1.0, 2.36, 4.5)]),
    Computed("docs/simulator.md", "| T1 zero-overlap end | {} (closed form) | {} |",
             lambda: [_e(".6f", layer_thickness_m=0.0, end_rule="zero_overlap", gravity_m_s2=0.0),
                      _e(".7f", layer_thickness_m=0.0, end_rule="zero_overlap", gravity_m_s2=0.0)]),
    Computed("docs/simulator.md", "| T2 α from e = 0.735 | {} / {} | {} / {} |",
             lambda: [format(d, f) for f in (".6f", ".7f") for d in _alphas()]),
    Computed("docs/simulator.md", "(`damping_alpha=None, dry_restitution=0.735` -> {})",
             lambda: [format(_alphas()[0], ".5f")]),
    Computed("docs/simulator.md", "(e = {}). `end_rule=\"zero_overlap\"` ends it at zero overlap (e = {},",
             lambda: [format(_dry_e("force_zero"), ".5f"), format(_dry_e("zero_overlap"), ".5f")]),
    Computed("docs/simulator.md", "e, peak overlap, contact time | 1, {} µm, 2.943 δ/v | 1 - {}, -{} rel., +{} rel. |",
             _t4),
    Computed("docs/simulator.md", "100/1 µm | 0.64420 / 0.63294 / 0.67034 / 0.64782 | {} / {} / {} / {} |",
             lambda: [_t5(250e-6, 2e-6), _t5(500e-6, 2e-6), _t5(250e-6, 10e-6), _t5(100e-6, 1e-6)]),
    Computed("docs/simulator.md", "T6 critical Stokes number {} (η_c = {} mPa s)", _t6),
    Computed("docs/simulator.md", "4πRγ cosΘ = {} N (Θ = 0)", lambda: [_sci(_bridge0(), 4)]),
    Computed("docs/simulator.md", "Bo | {}, {}, {}, {} mm, {}, {}, {} |", _groups),
    Computed("docs/simulator.md", "k'_el = {} MN/m^1.5 (Table 1) or from E and ν (Eq 7-8; ν = {} reproduces {} from {} GPa)",
             lambda: [f"{_base().contact.stiffness_n_m1_5 / 1e6:.0f}", _g(_base().contact.poisson_ratio),
                      f"{_hertz() / 1e6:.0f}", _g(_base().contact.youngs_modulus_pa / 1e9)]),
    Computed("docs/simulator.md", "`layer.lubrication_cutoff_m` (default {} µm)",
             lambda: [_g(_base().layer.lubrication_cutoff_m * 1e6)]),
    Computed("docs/simulator.md", "advancing angle going in (default {}°) and the receding angle coming out (default {}°)",
             lambda: [f"{math.degrees(_base().liquid.advancing_angle_rad):.0f}",
                      f"{math.degrees(_base().liquid.receding_angle_rad):.0f}"]),
    Computed("docs/simulator.md", "(`attraction_limit_m`; {} mm at 200 µm, {} mm at 50 µm, none at 1 mm)",
             lambda: [f"{_impact(layer_thickness_m=200e-6).attraction_limit_m * 1e3:.1f}",
                      f"{_impact(layer_thickness_m=50e-6).attraction_limit_m * 1e3:.2f}"]
             if math.isinf(_impact(layer_thickness_m=1e-3).attraction_limit_m) else ["finite at 1 mm"]),
    Computed("docs/simulator.md", "h_s >= R (1 - sin Θ_r) ({} µm at {}°)",
             lambda: [f"{_base().granule.radius_m * (1 - math.sin(_base().liquid.receding_angle_rad)) * 1e6:.1f}",
                      f"{math.degrees(_base().liquid.receding_angle_rad):.0f}"]),
    Computed("docs/simulator.md", "`rupture.height_m` = {} mm", lambda: [f"{_base().rupture.height_m * 1e3:.1f}"]),
    Computed("docs/simulator.md", "c = {} ({} mm at 250 µm, {} mm at 500 µm)",
             lambda: [_g(_base().rupture.withdrawal_constant), _rupture("film_withdrawal", 250e-6),
                      _rupture("film_withdrawal", 500e-6)]),
    Computed("docs/simulator.md", "the measured heights**: {} / {} mm (Lian, Θ = 0)",
             lambda: [_rupture("lian", 250e-6, receding_angle_rad=0.0),
                      _rupture("lian", 500e-6, receding_angle_rad=0.0)]),
    Computed("docs/simulator.md", "`numerics.rest_fraction` ({})", lambda: [_sci(_base().numerics.rest_fraction, 0)]),
    Computed("docs/simulator.md", "(`numerics.max_steps`, {}) and so is simulated time (`numerics.max_time_s`, {} s)",
             lambda: [str(_base().numerics.max_steps), _g(_base().numerics.max_time_s)]),
    Computed("docs/simulator.md", "Default tolerance `numerics.rtol = {}`", lambda: [_sci(_base().numerics.rtol, 0)]),
    Computed("docs/simulator.md", "{} steps for the default impact, {} of them in the contact, {} in the lubricated approach ({} rejection)",
             _steps),
    Computed("docs/simulator.md", "(0.{} % of E_kin at 200 µm)",
             lambda: [f"{_docs_numbers()['default_dissipated_share_of_e_kin']['bridge_viscous'] * 100:.1f}"[2:]]),
    Computed("docs/simulator.md", "The bridge's share of the dissipation ({} µJ of {} µJ at 200 µm)", _bridge_share),
    Computed("docs/simulator.md", "(Fig 12, 4.5 mPa s, up to sticking at {} mm)",
             lambda: [f"{_docs_numbers()['sticking_thickness_m']['4.5'] * 1e3:.2f}"]),
    Computed("docs/simulator.md", "the granule sticks only at {} mm",
             lambda: [f"{_docs_numbers()['sticking_thickness_m']['4.5'] * 1e3:.2f}"]),
    # the sizes of the compiled and reader sources ("~N lines": within 10 %)
    Computed("README.md", "circle fits; ~{} lines", lambda: ["~" + _lines_about("tracking/_edgefit.c")]),
    Computed("docs/tracking.md", "`tracking/_edgefit.c`, ~{} lines of C", lambda: ["~" + _lines_about("tracking/_edgefit.c")]),
    Computed("docs/recordings.md", "(~{} and ~{} lines with docs)",
             lambda: ["~" + _lines_about("tracking/io/_mraw.py"), "~" + _lines_about("tracking/io/_cine.py")]),
    # the camera's defaults and what follows from them
    Computed("docs/camera.md", "(gives the dry e_n scatter: {} ± {} over the {} sample drops", _dry_sample_scatter),
    Computed("docs/camera.md", "shutter time ({} µs), as many as keep the granule's path between two instants below {} px ({} at 2.4 m/s;",
             lambda: [_g(_camera().exposure_s * 1e6), _g(_camera().blur_step_px), _instants(2.4, _camera().exposure_s)]),
    Computed("docs/camera.md", "a 1000 fps camera with a 1 ms shutter at 2.36 m/s needs {})",
             lambda: [_instants(2.36, 1e-3)]),
    Computed("docs/camera.md", "Gaussian blur (σ = {} px), illumination with an {} % vertical gradient and {} % vignetting, {} Hz lamp flicker ({} %)",
             lambda: [_g(_camera().blur_sigma_px), _g(_camera().gradient * 100), _g(_camera().vignetting * 100),
                      _g(_camera().flicker_hz), _g(_camera().flicker_amplitude * 100)]),
    Computed("docs/camera.md", "a {} % pixel-gain pattern, shot noise (full well 16 000 e⁻) and read noise ({} e⁻)",
             lambda: [_g(_camera().pixel_gain_sd * 100), _g(_camera().read_noise_e)]),
    Computed("docs/camera.md", "`approach_frames` ({})", lambda: [str(_camera().approach_frames)]),
    Computed("docs/camera.md", "or at `max_frames` ({})", lambda: [str(_camera().max_frames)]),
    Computed("docs/camera.md", "impact velocity {} m/s, horizontal offset {} mm and velocity {} m/s, true film thickness {} µm",
             lambda: [_g(_scatter().impact_velocity_m_s), _g(_scatter().col_offset_m * 1e3),
                      _g(_scatter().horizontal_velocity_m_s), _g(_scatter().layer_thickness_m * 1e6)]),
    Computed("docs/camera.md", "granule diameter {} mm (Table 1", lambda: [_g(_scatter().granule_diameter_m * 1e3)]),
    Computed("docs/camera.md", "α_d ± {} %", lambda: [_g(_scatter().alpha_d * 100)]),
    Computed("docs/camera.md", "rupture height ± {} %", lambda: [_g(_scatter().rupture_height * 100)]),
    Computed("docs/camera.md", "the default {} keeps the edge unclipped", lambda: [_g(_camera().background_level)]),
    Computed("docs/camera.md", "the satellite is a fixed {} % of R", lambda: [_g(_camera().satellite_fraction * 100)]),
    Computed("docs/camera.md", "(`NUISANCES`: {} of them", lambda: _matrix()[:1]),
    Computed("docs/camera.md", "renders the {} cases x 2 drops", lambda: _matrix()[1:]),
    Computed("docs/camera.md", "`scale_5um` ({} x {} px, radius {} px at {} fps)", _scale_5um),
    # the tracker's rules (TrackSettings) as docs/tracking.md states them
    Computed("docs/tracking.md", "{} frames among the first {} (read in",
             lambda: [str(_track_settings().background_frames), str(4 * _track_settings().background_frames)]),
    Computed("docs/tracking.md", "**Granule** (`tracking.granule`): {} rays", lambda: [str(_track_settings().n_rays)]),
    Computed("docs/tracking.md", "plus a {} px systematic floor", lambda: [_g(_systematic())]),
    Computed("docs/tracking.md", "(each at least {} frames,", lambda: [str(_track_settings().min_rule_frames)]),
    Computed("docs/tracking.md", "`rest_s`): {} ms after the impact without a granule",
             lambda: [_g(_track_settings().lost_s * 1e3)]),
    Computed("docs/tracking.md", "(`FitSettings.rebound_span_s`, {} ms at the defaults; {} ms where no caller says; `after_rupture_s` given in a settings file wins), {} ms after a dry rebound left the wall, or once the granule has stayed within {} px along the rows for {} ms after the impact (it sticks; the fit's rest window is {} ms)",
             lambda: [_g(_fit_settings().rebound_span_s * 1e3), _g(_after_rupture_s() * 1e3),
                      _g(_track_settings().after_release_s * 1e3),
                      _g(_track_settings().rest_span_px), _g(_track_settings().rest_s * 1e3),
                      _g(_fit_settings().rest_window_s * 1e3)]),
    Computed("docs/tracking.md", "Bridge remnants are excluded for {} ms after the rupture", lambda: [_g(_remnant_s() * 1e3)]),
    Computed("docs/tracking.md", "interval / sqrt(12) = {} frame", lambda: [f"{1 / math.sqrt(12):.2f}"]),
    # the fits (FitSettings) as docs/restitution.md and docs/own_experiment.md state them
    Computed("docs/restitution.md", "through the last {} ms of free fall before the surface, excluding frames within {} mm of the surface",
             lambda: [_g(_fit_settings().approach_window_s * 1e3), _g(_fit_settings().surface_margin_m * 1e3)]),
    Computed("docs/restitution.md", "Gaussian prior g ± {} m/s²", lambda: [_g(_fit_settings().gravity_sigma_m_s2)]),
    Computed("docs/restitution.md", "points beyond {} robust sigmas", lambda: [_g(_fit_settings().clip_sigma)]),
    Computed("docs/restitution.md", "(x{} at 3 frames, x{} at 5, x{} at 20;", _student_t),
    Computed("docs/restitution.md", "up to {} ms of free flight after the bridge",
             lambda: [_g(_fit_settings().rebound_window_s * 1e3)]),
    Computed("docs/restitution.md", "Wet drops skip the first {} ms", lambda: [_g(_fit_settings().rebound_skip_s * 1e3)]),
    Computed("docs/restitution.md", "over the last {} ms of the track, at least its last {} frames, below {} m/s",
             lambda: [_g(_fit_settings().rest_window_s * 1e3), str(_fit_settings().min_frames),
                      _g(_fit_settings().rest_speed_m_s)]),
    Computed("docs/restitution.md", "windows are {}x / {}x as long",
             lambda: [_g(f) for f in _fit_settings().window_factors]),
    Computed("docs/restitution.md", "from 10 drops on a percentile bootstrap ({} resamples, seed 0)",
             lambda: [str(_stats().N_BOOTSTRAP)]),
    Computed("docs/restitution.md", "Student's t below {} drops", lambda: [str(_stats().SMALL_SAMPLE)]),
    Computed("docs/restitution.md", "Tukey fences ({} IQR)", lambda: [_g(_stats().OUTLIER_IQR_FACTOR)]),
    Computed("docs/own_experiment.md", "[default: what the rebound fit reads, {} ms]",
             lambda: [_g(_fit_settings().rebound_span_s * 1e3)]),
    Computed("docs/own_experiment.md", "the impact speed is fitted over up to {} ms, the rebound over up to {} ms",
             lambda: [_g(_fit_settings().approach_window_s * 1e3), _g(_fit_settings().rebound_window_s * 1e3)]),
    Computed("docs/own_experiment.md", "(the background model is built from {} of the first {} frames)",
             lambda: [str(_track_settings().background_frames), str(4 * _track_settings().background_frames)]),
    # compare's options and fit
    Computed("docs/compare.md", "layer thicknesses per simulated curve (default {})",
             lambda: [str(_compare_run().DEFAULT_CURVE_POINTS)]),
    Computed("docs/compare.md", "drops per condition drawn over their own simulation (default {})",
             lambda: [str(_compare_run().DEFAULT_DROP_FIGURES)]),
    Computed("docs/compare.md", "floored at {} (a condition whose drops", lambda: [_g(_model_fit().MIN_SIGMA_E_N)]),
    Computed("docs/compare.md", "floored at {} mm)", lambda: [_g(_model_fit().MIN_SIGMA_RUPTURE_MM)]),
    Computed("docs/compare.md", "(fitted in log10) | µm | {}-{} µm |", lambda: _bounds("cutoff_gap", "g")),
    Computed("docs/compare.md", "`liquid_advancing_angle_rad` | deg | {}-{}° |", lambda: _bounds("contact_angle_advancing", ".0f")),
    Computed("docs/compare.md", "`liquid_receding_angle_rad` | deg | {}-{}° |", lambda: _bounds("contact_angle_receding", ".0f")),
    Computed("docs/compare.md", "`rupture_withdrawal_constant` | 1 | {}-{} |", lambda: _bounds("rupture_constant", "g")),
    Computed("docs/CONTRACTS.md", "Default camera: {} fps, {} rows x {} cols, {} mm/px (granule ~{} px across), {}-bit.",
             lambda: [_g(_camera().fps), str(_camera().rows), str(_camera().cols), _g(_camera().mm_per_px),
                      f"{_base().granule.diameter_m * 1e3 / _camera().mm_per_px:.0f}", str(_camera().bit_depth)]),
    Computed("docs/tracking.md", "(default camera: {} x {}, {}-bit, {} fps, {} mm/px, granule {} px across with {} % asphericity",
             lambda: [str(_camera().rows), str(_camera().cols), str(_camera().bit_depth), _g(_camera().fps),
                      _g(_camera().mm_per_px), f"{_base().granule.diameter_m * 1e3 / _camera().mm_per_px:.0f}",
                      _g(_camera().asphericity * 100)]),
    Computed("docs/tracking.md", "blur {} px, {} us exposure", lambda: [_g(_camera().blur_sigma_px), _g(_camera().exposure_s * 1e6)]),
    Computed("docs/tracking.md", "(it moved less than {} px or {} R", lambda: _static()),
    Computed("docs/CONTRACTS.md", "(the tracked object moved less than {} px or {} R)", lambda: _static()),
    Computed("docs/own_experiment.md", "nearest first (up to {} levels)", lambda: [str(_metadata()._PARENT_LEVELS)]),
    # the batch
    Computed("docs/reliability.md", "`SCHEDULER_TIMEOUT_S` ({} s;", lambda: [_g(_scheduler_timeout())]),
    Computed("docs/reliability.md", "a digest of eight {} KiB blocks", lambda: [str(_outputs()._BLOCK // 1024)]),
]


def _t1b() -> list[float]:
    """T1b: the dry pair without gravity at four speeds."""
    return [_impact(layer_thickness_m=0.0, gravity_m_s2=0.0, impact_velocity_m_s=v).e_n
            for v in (0.5, 1.0, 2.36, 4.5)]


def _alphas() -> tuple[float, float]:
    from simulate.tsuji import damping_from_restitution
    return (damping_from_restitution(0.735, "force_zero"), damping_from_restitution(0.735, "zero_overlap"))


def _dry_e(rule: str) -> float:
    from simulate.tsuji import dry_restitution
    return dry_restitution(_base().contact.damping_alpha, rule)


def _bridge0() -> float:
    from simulate.bridge import bridge_force_at_contact_limit
    p = _base()
    return bridge_force_at_contact_limit(p.granule.radius_m, p.liquid.surface_tension_n_m, 0.0)


def _hertz() -> float:
    from simulate.forces import hertz_stiffness
    c = _base().contact
    return hertz_stiffness(c.youngs_modulus_pa, c.poisson_ratio, _base().granule.radius_m)


def _static() -> list[str]:
    from tracking import track
    return [_g(track._STATIC_PX), _g(track._STATIC_FRACTION)]


def _metadata():
    from tracking.io import metadata
    return metadata


def _systematic() -> float:
    from tracking.granule import SYSTEMATIC_PX
    return SYSTEMATIC_PX


def _remnant_s() -> float:
    from tracking import track
    return track._REMNANT_S


def _stats():
    from restitution.condition import stats
    return stats


def _compare_run():
    from restitution.condition import compare_run
    return compare_run


def _model_fit():
    from restitution.condition import model_fit
    return model_fit


def _bounds(name: str, fmt: str) -> list[str]:
    p = _model_fit().FITTABLE[name]
    return [format(p.lower / p.to_si, fmt), format(p.upper / p.to_si, fmt)]


def _scheduler_timeout() -> float:
    from restitution.batch import executor
    return executor.SCHEDULER_TIMEOUT_S


def _outputs():
    from restitution import outputs
    return outputs


def _matches_count(printed: str, code: str) -> bool:
    if printed.startswith("~") and code.startswith("~"):      # "~600 lines": within 10 %
        return abs(float(printed[1:]) - float(code[1:])) <= 0.1 * float(code[1:])
    return printed == code


def computed_failures(check: Computed, doc_text: str) -> list[str]:
    """Where the doc's phrase prints other numbers than the code gives (empty: none)."""
    found = check.pattern().findall(_squash(doc_text))
    if not found:
        return [f"{check.doc}: the phrase {check.template!r} is gone (update COMPUTED)"]
    expected = list(check.values())
    problems = []
    for match in found:
        printed = ([match] if isinstance(match, str) else list(match)) if check.template.count("{}") else []
        if printed and expected and expected[0].startswith("~"):
            printed = ["~" + p for p in printed]
        if not (len(printed) == len(expected) and all(map(_matches_count, printed, expected))):
            problems.append(f"{check.doc}: {check.template!r} prints {printed}; the code gives {expected}")
    return problems


@pytest.mark.parametrize("check", COMPUTED, ids=lambda c: c.id)
def test_the_docs_print_what_the_code_gives(check: Computed) -> None:
    problems = computed_failures(check, _doc_text(check.doc))
    assert not problems, "\n".join(problems)


def test_a_computed_phrase_with_another_number_fails() -> None:
    # the probe: docs/simulator.md's T11 row with the Stokes number changed, and without the row
    check = next(c for c in COMPUTED if c.template.startswith("Bo |"))
    text = _doc_text(check.doc)
    assert computed_failures(check, text) == []
    assert "prints ['106.055'" in computed_failures(check, text.replace("106.054,", "106.055,"))[0]
    assert "is gone" in computed_failures(check, text.replace("Bo |", "Bond |"))[0]
    # "~N lines" holds within 10 %
    assert _matches_count("~600", "~606") and not _matches_count("~500", "~606")


def test_the_plausible_ranges_table_is_the_code_s() -> None:
    # docs/recordings.md's table of PLAUSIBLE (tracking/io/metadata.py), row by row
    plausible = _metadata().PLAUSIBLE
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \|", _doc_text("docs/recordings.md"), re.M)
    table = {key: cell for key, cell in rows if key in plausible}
    assert len(table) >= 10, table
    for key, cell in table.items():
        p = plausible[key]
        printed = [float(n) for n in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", cell)]
        expected = ([0.0] if p.zero else []) + [p.low, p.high]
        assert printed == expected, f"docs/recordings.md: {key} reads {cell.strip()!r}; the code has {expected}"
