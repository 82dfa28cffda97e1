"""A self-contained HTML report of a thesis reproduction.

The page embeds every figure as a base64 PNG, carries its own CSS and links to nothing outside
itself. It shows, in order: a summary (how many claims were confirmed / refuted), each figure beside
the thesis's caption and what the thesis says about it, the claims table (thesis value, measured
value, verdict, the choices it rests on and why), the verdicts' sensitivity to those choices
(when run), further comparisons, the errata (every thesis equation we corrected, and
how we know), and the provenance of the run.

The data objects (``Claim``, ``FigureEntry``, ``Erratum``, ``Provenance``) are plain dataclasses;
``ddmr.reproduce`` fills them from measurements, this module only renders them.
"""

from __future__ import annotations

import base64
import html
from collections import Counter
from dataclasses import asdict, dataclass, field

__all__ = ["VERDICTS", "Claim", "FigureEntry", "Erratum", "Provenance", "ERRATA", "render_report",
           "claims_to_json"]

VERDICTS = ("confirmed", "refuted", "not measurable")


@dataclass(frozen=True)
class Claim:
    """One thesis claim as measured.

    ``measured`` holds the numbers the verdict was computed from (name -> value, SI units in
    the name); ``tolerance`` states the rule; ``why`` explains the verdict in one or two sentences.
    ``assumptions``: the choices the verdict rests on (name -> the value used, e.g. "position
    band" -> "1 cm"). ``sensitivity``: for each choice that was varied, value -> the verdict at
    that value (filled by the sensitivity runs; empty when they were not run).
    """

    id: str
    figures: str
    claim: str
    thesis_value: str
    measured_text: str
    verdict: str
    tolerance: str
    why: str
    measured: dict[str, float] = field(default_factory=dict)
    assumptions: dict[str, str] = field(default_factory=dict)
    sensitivity: dict[str, dict[str, str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    @property
    def depends_on(self) -> tuple[str, ...]:
        """The varied choices across whose values the verdict flips."""
        return tuple(name for name, verdicts in self.sensitivity.items()
                     if len(set(verdicts.values())) > 1)


@dataclass(frozen=True)
class FigureEntry:
    """A rendered figure: file name, PNG bytes, the thesis's caption and claims, our run."""

    file: str
    number: str
    caption: str
    thesis_says: str
    ours: str
    png: bytes


@dataclass(frozen=True)
class Erratum:
    """A thesis equation we corrected: where, what is printed, what we use, how we know."""

    where: str
    printed: str
    corrected: str
    evidence: str
    tests: str


@dataclass(frozen=True)
class Provenance:
    version: str
    commit: str
    date: str
    command: str
    runtime_s: float
    python: str
    platform: str


ERRATA: tuple[Erratum, ...] = (
    Erratum("eq 3.10", "ẋ_r = rφ̇_r/2 − rφ̇_l/2",
            "v = r(φ̇_r + φ̇_l)/2",
            "The thesis's own eq 3.12-3.13 use the plus sign, and equal torques drive the robot "
            "straight in its Figs 5.2-5.4; with the minus sign equal wheel speeds would not move "
            "the robot at all.",
            "tests/test_model.py::test_constraints_and_null_space_match_eqs_3_14_3_16_3_18, "
            "tests/test_model.py::test_kinematics_round_trip_and_com_velocity"),
    Erratum("eq 3.53", "(I + 2I_wD²/r²) ω̇ − m_c a ω v = D(τ_r − τ_l)/r",
            "… + m_c a ω v = D(τ_r − τ_l)/r",
            "With '+' the body form equals the wheel form (eq 3.50-3.51) to machine precision and "
            "kinetic energy is conserved at zero torque (V̄ is skew-symmetric); with '−' the "
            "energy grows without bound.",
            "tests/test_model.py::"
            "test_body_form_derived_and_coded_agree_and_the_printed_minus_does_not, "
            "tests/test_model.py::test_energy_argument_fixes_the_coriolis_sign"),
    Erratum("Table 5.1", "d = 0.1 m, L = 0.5 m",
            "a = 0.1 m (centre-of-mass offset), D = L/2 = 0.25 m",
            "Chapter 3 names the centre-of-mass offset a and defines D as the distance from the "
            "axle centre to each wheel (text after eq 3.18); the table's d and L are the same "
            "quantities under other names, L being the full wheel separation.",
            "tests/test_reproduce.py::test_table_5_1_interpretation_is_the_default, "
            "tests/test_model.py::test_mass_matrix_and_coriolis_numerically_at_table_5_1"),
    Erratum("eq 4.12", "s₂ = θ̇_e + G(θ_e) with weights in |z|",
            "s₂ = ż + G_trans(z), z = x_e − y_e",
            "Eq 4.13 and the control law eq 4.16-4.18 that follow are derived from a surface in "
            "z; θ_e inside s₂ is a copy of eq 4.5.",
            "tests/test_outer.py::test_thesis_law_matches_eq_4_18, "
            "tests/test_outer.py::test_sliding_variables_eq_4_17"),
    Erratum("eq 4.24", "g₂ = g if |s| ≤ 1, 1 if |s| > 1",
            "g₂ = g if |s| ≥ 1, 1 if |s| < 1 (as eq 2.45)",
            "Chapter 2's reaching law (eq 2.45) has the cases the other way round; only that order "
            "gives the fast reaching (large exponent far from the surface) the law is designed "
            "for.",
            "tests/test_reaching.py::test_regime_far_from_surface, "
            "tests/test_reaching.py::test_g2_boundary_is_closed_at_one"),
    Erratum("eq 4.29-4.30", "φ̈ = φ̈_d + G(e) + R(s)",
            "u = φ̈_d + G′(e) ė + R(s)",
            "Differentiating s = ė + G(e) gives ṡ = ë + G′(e)ė, so G′(e)ė is what cancels; the "
            "printed law is offered as the 'thesis-literal' variant and measured in the "
            "comparison section of this report.",
            "tests/test_inner.py::test_thesis_literal_variant_uses_g_instead_of_g_prime_e_dot, "
            "tests/test_inner.py::test_thesis_literal_variant_is_measurably_different"),
    Erratum("eq 2.35", "ε = (β/α)^{1/(1−δ)}",
            "ε = 1 (Table 5.3)",
            "Table 5.3 states ε = 1 for every surface, which is what was simulated; eq 2.35 would "
            "give ε = (1/5)^{2.5} ≈ 0.018 for the inner surface.",
            "tests/test_surfaces.py::test_table_53_gains_are_the_schema_defaults"),
    Erratum("Table 5.2", "v_r = 2 m/s, ω_r = 2 rad/s with x_d = 1 + cos t, y_d = 1 + sin t",
            "both Ω = 1 (the written trajectory: v_d = ω_d = 1) and Ω = 2 (v_d = ω_d = 2)",
            "A unit circle traversed at Ω rad/s has v_d = Ω m/s and ω_d = Ω rad/s, so cos(t) and "
            "v_r = ω_r = 2 cannot both hold; the claims table measures both readings.",
            "tests/test_tracking.py::test_grid_converges, "
            "tests/test_reproduce.py::test_velocity_claim_reports_both_readings_of_table_5_2"),
)


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;width:100%;font-size:.92em;margin:1em 0}
th,td{border:1px solid #ccc;padding:.35em .5em;vertical-align:top;text-align:left}
th{background:#f3f3f3}
.fig{display:flex;gap:1.2em;align-items:flex-start;border-bottom:1px solid #eee;padding:1em 0}
.fig img{max-width:640px;width:58%;border:1px solid #ddd}
.fig .txt{flex:1}
.cap{font-weight:600}.says{font-style:italic;color:#444}
.confirmed{background:#e3f4e1}.refuted{background:#fbe1df}.not-measurable{background:#eee}
.verdict{font-weight:700;white-space:nowrap}
.summary{font-size:1.1em;background:#f7f7f7;border:1px solid #ddd;padding:.8em 1em}
code{background:#f3f3f3;padding:0 .2em}
.small{font-size:.85em;color:#555}
.depends{font-weight:700;color:#8a4b00;background:#fff1d6}
"""


def _e(text: str) -> str:
    return html.escape(str(text), quote=True)


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _summary(claims: list[Claim]) -> str:
    counts = Counter(c.verdict for c in claims)
    parts = ", ".join(f"<b>{counts.get(v, 0)}</b> {v}" for v in VERDICTS)
    return (f'<p class="summary">{len(claims)} claims of thesis chapter 5 checked against our '
            f"simulations: {parts}.</p>")


def _figure_block(fig: FigureEntry) -> str:
    return (f'<div class="fig" id="{_e(fig.file)}">{_img(fig.png, fig.caption)}'
            f'<div class="txt"><p class="cap">{_e(fig.number)}: {_e(fig.caption)}</p>'
            f'<p class="says">Thesis: {_e(fig.thesis_says)}</p>'
            f"<p>Ours: {_e(fig.ours)}</p><p class=\"small\"><code>{_e(fig.file)}</code></p>"
            "</div></div>")


def _assumptions(c: Claim) -> str:
    """The choices a verdict rests on, and whether it flips across the varied ones."""
    items = "; ".join(f"{_e(k)} {_e(v)}" for k, v in c.assumptions.items()) or "—"
    if c.depends_on:
        items += (f'<br><span class="depends">depends on the choice: '
                  f'{_e(", ".join(c.depends_on))}</span>')
    elif c.sensitivity:
        items += '<br><span class="small">same verdict at every value tried</span>'
    return items


def _sensitivity_table(claims: list[Claim]) -> str:
    """Claim × (choice, value) verdicts of the sensitivity runs; flipped rows marked."""
    columns = list(dict.fromkeys((name, value) for c in claims
                                 for name, verdicts in c.sensitivity.items()
                                 for value in verdicts))
    if not columns:
        return ""
    head = ("<tr><th>id</th><th>verdict</th>"
            + "".join(f"<th>{_e(n)} {_e(v)}</th>" for n, v in columns)
            + "<th>depends on the choice</th></tr>")
    rows = []
    for c in claims:
        cells = "".join(
            f'<td class="{_e(c.sensitivity.get(n, {}).get(v, "").replace(" ", "-"))}">'
            f'{_e(c.sensitivity.get(n, {}).get(v, "—"))}</td>' for n, v in columns)
        flips = ", ".join(c.depends_on)
        rows.append(f'<tr id="sens-{_e(c.id)}"><td>{_e(c.id)}</td><td>{_e(c.verdict)}</td>'
                    f'{cells}<td class="{"depends" if flips else ""}">{_e(flips or "no")}</td>'
                    "</tr>")
    flipped = [c.id for c in claims if c.depends_on]
    intro = (f"<p>{len(flipped)} of {len(claims)} verdicts depend on the choice"
             + (f": {_e(', '.join(flipped))}" if flipped else "") + ".</p>")
    return intro + f'<table class="sensitivity">{head}{"".join(rows)}</table>'


def _claims_table(claims: list[Claim]) -> str:
    rows = []
    for c in claims:
        css = c.verdict.replace(" ", "-")
        rows.append(
            f'<tr class="{css}" id="claim-{_e(c.id)}"><td>{_e(c.id)}</td><td>{_e(c.figures)}</td>'
            f"<td>{_e(c.claim)}</td><td>{_e(c.thesis_value)}</td><td>{_e(c.measured_text)}</td>"
            f'<td class="verdict">{_e(c.verdict)}</td><td>{_e(c.tolerance)}</td>'
            f"<td>{_assumptions(c)}</td><td>{_e(c.why)}</td></tr>")
    head = ("<tr><th>id</th><th>figure</th><th>claim</th><th>thesis value</th><th>measured</th>"
            "<th>verdict</th><th>tolerance / rule</th><th>rests on</th><th>why</th></tr>")
    return f'<table class="claims">{head}{"".join(rows)}</table>'


def _errata_table(errata: tuple[Erratum, ...]) -> str:
    head = ("<tr><th>where</th><th>printed</th><th>we use</th><th>how we know</th>"
            "<th>test</th></tr>")
    rows = "".join(
        f"<tr><td>{_e(x.where)}</td><td>{_e(x.printed)}</td><td>{_e(x.corrected)}</td>"
        f"<td>{_e(x.evidence)}</td><td><code>{_e(x.tests)}</code></td></tr>" for x in errata)
    return f"<table>{head}{rows}</table>"


def render_report(figures: list[FigureEntry], claims: list[Claim], *,
                  comparisons: list[FigureEntry] = (), notes: list[str] = (),
                  errata: tuple[Erratum, ...] = ERRATA, provenance: Provenance,
                  robots_html: str = "", sensing_html: str = "",
                  navigation_html: str = "", slip_html: str = "") -> str:
    """The complete HTML page (a string). ``notes`` are paragraphs of plain text placed after
    the summary (the experiment choices); ``robots_html``, a table of the thesis cascade on
    real robots, gets its own section."""
    prov = provenance
    notes_html = "".join(f"<p>{_e(n)}</p>" for n in notes)
    parts = [
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">",
        "<title>ddmr: reproduction of thesis chapter 5</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Reproduction of thesis chapter 5 (simulation and result analysis)</h1>",
        _summary(claims),
        "<h2>Experiment choices</h2>", notes_html,
        "<h2>Figures</h2>",
        "<p>Figures 5.1 and 5.8 are Simulink block diagrams, not results; they are not "
        "reproduced.</p>",
        "".join(_figure_block(f) for f in figures),
        "<h2>Claims</h2>",
        "<p>Each verdict is computed from the runs by a rule with an explicit tolerance "
        "(column 'tolerance / rule'); none is written by hand.</p>",
        _claims_table(claims),
    ]
    sensitivity = _sensitivity_table(claims)
    if sensitivity:
        parts += ["<h2>Sensitivity of the verdicts to the choices</h2>",
                  "<p>Every claim re-evaluated with one choice changed at a time: the guard "
                  "floor (closed-loop runs and baselines simulated again) and the position band "
                  "(the same runs measured again). A verdict that differs between values "
                  "depends on the choice; the column 'rests on' of the claims table says "
                  "which.</p>", sensitivity]
    if robots_html:
        parts += ["<h2>On robots that exist</h2>",
                  "<p>The thesis cascade, as published and with conditional anti-windup, on the "
                  "real robot presets' scaled thesis circle, without and with Table 5.4's "
                  "disturbances at the same accelerations (docs/robots.md, docs/limits.md). "
                  "Each robot's motors, drivers and limits bound the plant.</p>", robots_html]
    if sensing_html:
        parts += ["<h2>With real sensing</h2>",
                  "<p>The thesis cascade on thesis-circle fed the exact state, quantised "
                  "encoders with exact-arc odometry, and an EKF fusing them with a gyro and "
                  "pose fixes (docs/sensing.md); every error measured on the true state.</p>",
                  sensing_html]
    if navigation_html:
        parts += ["<h2>With a planned reference</h2>",
                  "<p>The thesis cascade tracking a path planned through each built-in map "
                  "(docs/navigation.md), the robot's footprint checked against the map at "
                  "every control step.</p>", navigation_html]
    if slip_html:
        parts += ["<h2>When the wheels slip</h2>",
                  "<p>The thesis cascade, as published and with conditional anti-windup, and two "
                  "baselines on the circle with wheels that slip (docs/traction.md): the thesis "
                  "robot and both TurtleBots on a floor of μ = 0.3 and on a split-μ floor (0.8 "
                  "under the right wheel, 0.1 under the left), beside the same run on rolling "
                  "wheels.</p>", slip_html]
    if comparisons:
        parts += ["<h2>Further comparisons</h2>",
                  "".join(_figure_block(f) for f in comparisons)]
    parts += [
        "<h2>Errata</h2>",
        "<p>Thesis equations we corrected before simulating, and how we know.</p>",
        _errata_table(errata),
        "<h2>Provenance</h2><table>",
        f"<tr><th>ddmr version</th><td>{_e(prov.version)}</td></tr>",
        f"<tr><th>git commit</th><td><code>{_e(prov.commit)}</code></td></tr>",
        f"<tr><th>date (UTC)</th><td>{_e(prov.date)}</td></tr>",
        f"<tr><th>command</th><td><code>{_e(prov.command)}</code></td></tr>",
        f"<tr><th>runtime</th><td>{prov.runtime_s:.2f} s</td></tr>",
        f"<tr><th>python / platform</th><td>{_e(prov.python)} / {_e(prov.platform)}</td></tr>",
        "</table></body></html>",
    ]
    return "".join(parts)


def claims_to_json(claims: list[Claim], provenance: Provenance) -> dict:
    """The claims table as plain data (for ``claims.json``)."""
    counts = Counter(c.verdict for c in claims)
    return {"summary": {v: counts.get(v, 0) for v in VERDICTS},
            "depends_on_the_choice": [c.id for c in claims if c.depends_on],
            "claims": [{**asdict(c), "depends_on": list(c.depends_on)} for c in claims],
            "provenance": asdict(provenance)}
