"""Which of a run's events make a sweep case a warning (contact lost, end stop hit, energy runaway, a guide
face the tick cannot resolve), each in one line.

A run with such an event finished and has numbers, but they describe a
machine that left the model's intended regime (a roller off its guide, a shoe
on its end stop, the lateral energy growing far beyond what the fault can put
in, a fault too short for the control tick), so the sweep records it with status ``warning``, not ``ok``.

The plants report their events in ``SimResult.meta["events"]``;
:func:`run_warnings` is the one place the sweep reads them, through the
plants' own record (:class:`hoist_mj.sim.events.Events`).
"""

from __future__ import annotations

from hoist_mj.sim.events import EVENT_CONTACT_LOST, EVENT_END_STOP, EVENT_FACE, EVENT_RUNAWAY, Events

#: The events that make a warning, in the order they are listed.
WARNING_EVENTS = ("contact_lost", "end_stop_hit", "energy_runaway", "face_unresolved")


_KEYS = {EVENT_CONTACT_LOST: "contact_lost", EVENT_END_STOP: "end_stop_hit", EVENT_RUNAWAY: "energy_runaway",
         EVENT_FACE: "face_unresolved"}


def run_warnings(events: dict | None) -> list[dict]:
    """The warnings in a run's events, ``[{"event", "shoe", "t_s", "text"}]`` (empty when there are none).

    One entry per event kind (``WARNING_EVENTS`` order); ``text`` joins that
    kind's lines of :meth:`hoist_mj.sim.events.Events.warnings` (the one
    formatter); ``shoe`` (1-based) and ``t_s`` (s) are those of its first
    occurrence, ``None`` where the run does not tell them.
    """
    if not isinstance(events, dict):
        return []
    ev = Events.from_dict(events)
    lines: dict[str, list[str]] = {}
    for line in ev.warnings():
        lines.setdefault(_KEYS[line.split(":", 1)[0]], []).append(line)
    first_loss = min(ev.contact_losses, key=lambda c: (c.start, c.shoe), default=None)
    stop_times = ev.end_stop_times_s if len(ev.end_stop_times_s) == len(ev.end_stop_hits) else ()
    first_stop = min(zip(stop_times, ev.end_stop_hits), default=(None, ev.end_stop_hits[0] if ev.end_stop_hits
                                                                  else None))
    where = {"contact_lost": (first_loss.shoe, first_loss.start) if first_loss else (None, None),
             "end_stop_hit": (first_stop[1], first_stop[0]),
             "energy_runaway": (None, ev.energy_runaway_time_s), "face_unresolved": (None, None)}
    return [{"event": key, "shoe": where[key][0], "t_s": where[key][1], "text": "; ".join(lines[key])}
            for key in WARNING_EVENTS if key in lines]


def warning_text(warnings: list[dict]) -> str:
    """The ``warning`` cell of ``results.csv``: every warning's text, ``"; "``-separated."""
    return "; ".join(w["text"] for w in warnings)
