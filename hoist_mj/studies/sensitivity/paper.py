"""The sensitivity study against the paper's Fig 8 findings: agreement and the reasons, in prose.

Everything here is a pure function of the study's result table (the content of
``sensitivity.json``) and its context (:func:`.engine.study_context`, the
numbers the reasons quote, saved in ``sensitivity_summary.json``): the same
table gives the same text, whatever was asked before, and the text can be
regenerated from the saved files alone.
"""

from __future__ import annotations

import math

#: The paper's findings (its Fig 8 and text), as checked by :func:`compare_with_paper`.
PAPER_FINDINGS = (
    "a heavier container gives a lower impact acceleration",
    "the container mass is the most sensitive parameter",
    "raising any other parameter gives a higher impact acceleration",
    "the step height is the next most important parameter",
)
#: Two elasticities within this relative gap are a tie for the ranking.
TIE_TOLERANCE = 0.05
#: How an ``agree`` value reads.
MARKS = {True: "agrees", False: "differs", "partly": "partly agrees", None: "n/a"}
#: Parameters whose effect is the shoe mode's overshoot (:func:`peak_mechanism`).
_SHOE_MODE = "the index is the shoe mode's overshoot (see what makes the peak)"


def ranking(table: dict) -> list[str]:
    """Parameters with a finite elasticity, most sensitive (largest |E|) first."""
    finite = [n for n in table if math.isfinite(table[n]["elasticity"])]
    return sorted(finite, key=lambda n: -abs(table[n]["elasticity"]))


def peak_mechanism(context: dict) -> str:
    """What makes the first-impact peak: the envelope climb and the shoe mode, with the model's numbers."""
    hz, zeta, climb = (context.get("shoe_mode_hz"), context.get("shoe_mode_damping_ratio"),
                       context.get("envelope_climb_s"))
    if hz is None:
        return ""
    quarter = 0.25 / hz
    lead = (f"The first-impact peak comes {context['peak_delay_s'] * 1e3:.0f} ms after the first contact: about"
            if context.get("peak_delay_s") is not None else "The first-impact peak follows")
    climb_text = (f"the envelope climb ({climb * 1e3:.1f} ms = sqrt(2 R h) / v) plus " if climb is not None
                  else "the climb over the fault's envelope plus ")
    text = (f"{lead} {climb_text}a quarter period "
            f"({quarter * 1e3:.0f} ms) of the {hz:.1f} Hz shoe mode (zeta = {zeta:.2f}). The index is that mode's "
            "overshoot, passed to the container by the buffer")
    if context.get("translation_mode_hz") is not None:
        text += f", not a swing of the container's own {context['translation_mode_hz']:.2f} Hz translation mode"
    return text + "."


def reason(name: str, context: dict, elasticity: float | None = None) -> str:
    """The mechanism behind parameter ``name``'s effect on the index, quoting the model's numbers ("" if none).

    ``elasticity``: the measured one, where the mechanism's direction depends on the plant.
    """
    if name == "J":
        l1, l2 = context["l_h1_m"], context["l_h2_m"]
        if math.isclose(l1, l2):
            return (f"the index is the lateral acceleration at the centre of mass, and with the shoes "
                    f"symmetric about it (l_h1 = l_h2 = {l1:g} m) translation and pitch are decoupled "
                    "(the coupling stiffness goes as l_h2 - l_h1), so J moves only the pitch; the paper's "
                    "shoes were probably not symmetric, or its index was not taken at the centre of mass")
        return f"l_h1 = {l1:g} m and l_h2 = {l2:g} m couple pitch and translation only weakly"
    if name in ("c_r", "c_s"):
        if elasticity is not None and elasticity > 0:
            return (f"{_SHOE_MODE}; here the damping force c*d(delta)/dt on the impact adds more than the extra "
                    "damping takes off that overshoot, as in the paper (the effect is small: E = "
                    f"{elasticity:+.3f})")
        return (f"{_SHOE_MODE}; more damping damps that overshoot more than its own force c*d(delta)/dt adds. "
                "The paper's Adams contact met a sharp edge, where the damping force on the impact "
                "velocity can itself make the peak; here the roller rolls over the edge on its radius")
    if name == "speed":
        return (f"{_SHOE_MODE}; the climb is already shorter than that mode's quarter period, so the roller meets "
                "nearly a step and a faster hoist sharpens it only a little")
    if name == "m_r":
        if elasticity is not None and elasticity < 0:
            return (f"{_SHOE_MODE}; on this plant a heavier shoe lowers the peak slightly (E = {elasticity:+.3f}). "
                    "Across plants the sign of m_r's effect trades against the dampings' (docs/calibration.md: "
                    "correlation -0.83 with c_s's over 512 random plants), so no fit gave the paper all nine signs")
        return (f"{_SHOE_MODE}; a heavier shoe lowers that mode (the climb looks sharper to it) and adds inertia, "
                "both raising the peak a little")
    if name in ("k_r", "k_s"):
        return ("the roller and buffer springs act in series between the step and the container, so each "
                "one's stiffness raises the transmitted force by less than proportionally")
    if name == "step_height":
        return ("the response to a displacement input is proportional to it in the linear model (E = +1); "
                "the prototype adds the sqrt(2 R h) envelope and unilateral contact, a small departure")
    if name == "m":
        return ("the force through the buffers is set by the step and the springs, and the container's "
                "acceleration is that force over its mass (E -> -1)")
    return ""


def _peak_span(entry: dict) -> str:
    pk = entry["impact_peak"]
    lo, hi = pk[0], pk[-1]
    if lo is None or hi is None:
        return "failed at an end of the range"
    return (f"{lo:.4f} -> {hi:.4f} m/s^2 from {entry['factors'][0]:g}x to {entry['factors'][-1]:g}x "
            f"(E = {entry['elasticity']:+.3f})")


def compare_with_paper(table: dict, context: dict) -> list[dict]:
    """The paper's findings, each ``{"finding", "agree" (True, False, "partly" or None), "text"}``.

    ``table`` is ``{parameter: entry}`` as in ``sensitivity.json``, ``context``
    as :func:`hoist_mj.studies.sensitivity.engine.study_context`; a finding
    about a parameter that was not varied is left out.
    """
    out = []
    rank = ranking(table)

    def add(finding, agree, text):
        out.append({"finding": finding, "agree": agree, "text": text})

    def E(n):
        return table[n]["elasticity"]

    def why(n):
        return reason(n, context, table[n]["elasticity"] if n in table else None)

    def tied(a, b):
        return abs(abs(E(a)) - abs(E(b))) <= TIE_TOLERANCE * max(abs(E(a)), abs(E(b)))

    if "m" in table:
        m = table["m"]
        agree = m["trend"] == "decreasing" and m["elasticity"] < 0
        add(PAPER_FINDINGS[0], agree, f"container mass: impact peak {_peak_span(m)}, {m['trend']}. Why: {why('m')}")
        if rank:
            top = rank[0]
            text = "ranking by |E| at the default: " + ", ".join(f"{n} {E(n):+.3f}" for n in rank) + "."
            if top == "m":
                agree = True
            elif tied(top, "m"):
                agree = "partly"
                text += (f" m ties with {top} (|E| {abs(E('m')):.3f} vs {abs(E(top)):.3f}, within "
                         f"{100 * TIE_TOLERANCE:.0f} %). Why: {why(top)}; and {why('m')}.")
            else:
                agree = False
                text += (f" Our most sensitive parameter is {top} (|E| = {abs(E(top)):.3f} vs {abs(E('m')):.3f} "
                         f"for m). Why: {why(top)}.")
            add(PAPER_FINDINGS[1], agree, text)
    others = [n for n in table if n != "m"]
    if others:
        up = [n for n in others if E(n) > 0 and table[n]["trend"] == "increasing"]
        not_up = [n for n in others if n not in up]
        text = (f"{len(up)} of {len(others)} raise the impact peak monotonically"
                + (": " + ", ".join(f"{n} (E = {E(n):+.3f})" for n in up) if up else "") + ".")
        for n in not_up:
            text += f" {n}: {_peak_span(table[n])}, {table[n]['trend']}. Why: {why(n)}."
        weak = [n for n in up if abs(E(n)) < 0.1]
        if weak:
            text += " Weak (|E| < 0.1): " + ", ".join(weak) + ". " + " ".join(f"{n}: {why(n)}." for n in weak)
        add(PAPER_FINDINGS[2], True if not not_up else ("partly" if up else False), text)
    if "step_height" in table and rank:
        pos = rank.index("step_height") + 1 if "step_height" in rank else None
        want = 2 if "m" in rank else 1
        if pos is None:
            add(PAPER_FINDINGS[3], None, "step height: elasticity unavailable (failed runs).")
        else:
            text = f"step height: {_peak_span(table['step_height'])}, rank {pos} of {len(rank)} by |E|."
            if pos == want:
                agree = True
            elif "m" in rank and pos == 1 and tied("step_height", "m"):
                agree = "partly"
                text += " It ties with m for first place (see above), ahead of every other parameter."
            else:
                agree = False
                text += " Ahead of it: " + ", ".join(f"{n} ({E(n):+.3f})" for n in rank[:pos - 1]) + "."
            if len(rank) > pos:
                nxt = rank[pos] if rank[pos] != "m" else (rank[pos + 1] if len(rank) > pos + 1 else None)
                if nxt:
                    text += f" Next after it and m: {nxt} (E = {E(nxt):+.3f})."
            add(PAPER_FINDINGS[3], agree, text)
    return out
