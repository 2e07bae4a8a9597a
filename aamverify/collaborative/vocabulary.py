"""What every semantics of the Collaborative protocol must agree on, in one place.

``docs/protocols/collaborative.md`` names the rules R1–R9; each encoding — the numba kernel
(:mod:`.explicit`), the bounded Z3 and CP-SAT searches (:mod:`.bounded`), the two inductions
(:mod:`.induction`), the reference interpreter (:mod:`.reference`) and the lockstep
interpreter (:mod:`.lockstep`) — labels the code of
each rule with its label, so a reader can put them side by side (``tests/test_layers.py``
checks that every label occurs in every one). The properties and their parts, the event and
violation kinds of a trace, the phases of an aircraft between events, and the tick view of
time (Q, H, E) are defined here once and imported by all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "APPEAR", "ARRIVE", "ARRIVED", "CELL_CLASH", "EDGE_CLASH", "ENTER", "EVENTS", "FLYING",
    "ILLEGAL_MOVE", "KINDS", "LATE", "LEFT_LATTICE", "MONITOR_KINDS", "OK", "PARTS", "PART_KINDS",
    "PART_STATEMENTS", "PHASES", "PREEMPTED", "PROPERTIES", "PROPERTY_OF", "RESERVE", "RULES",
    "STATEMENTS", "STUCK", "TimingView", "VIOLATIONS", "WAIT", "WAITING",
]

#: The document's rules, each in one line (the document states them in full).
RULES = {
    "R1": "holding: an aircraft that enters cell c at tick t holds c over [t, t + Q) and "
          "crosses into its next cell at t + Q",
    "R2": "events: an aircraft acts at its own cell boundaries; events in tick order, at "
          "equal ticks higher priority first",
    "R3": "filed departures: a regular holds its origin over [o, o + Q) from the start; the "
          "intruder holds nothing until it has entered",
    "R4": "request: on entering a cell (and at departure) reserve a free candidate for "
          "[t + Q, t + 2Q): the planned cell, else the nearest to the destination, the "
          "smaller turn, clockwise first",
    "R5": "pre-emption: a candidate held only by lower-priority not-yet-started reservations "
          "is free; taking it displaces them, and each re-negotiates, highest priority first",
    "R6": "no free candidate: stuck (with rescue: take any peer's not-yet-started "
          "reservation); each aircraft decides at most once per negotiation round",
    "R7": "release: a reservation lasts until its interval ends (early release: E ticks "
          "before); the destination's hold ends one cell time after arrival",
    "R8": "intruder: it waits outside while its entry cell is held and retries; the regulars "
          "keep to their strategic plans while the planned cell is free",
    "R9": "horizon: every aircraft arrives within H cell times of its first entry attempt",
    # the progress variant's (models/collaborative-progress.toml); off in every other file
    "R10": "guard: a candidate that would take the last free progress cell of a flying "
           "higher-priority aircraft ranks after every unguarded one of its mode",
    "R11": "push: a leader that its round leaves no closer takes a progress cell as a rescue "
           "does, the displaced re-negotiating with backtracking",
}

PROPERTIES = ("exclusivity", "termination", "legality")
STATEMENTS = {
    "exclusivity": "no cell is held by two aircraft over overlapping intervals, and no edge is "
                   "crossed by two aircraft in opposite directions at the same instant",
    "termination": "every aircraft reaches its destination within H cell times of its first "
                   "entry attempt; no aircraft is ever left without a legal next cell (no "
                   "deadlock, no livelock, no stuck state)",
    "legality": "every move is to a neighbouring cell inside the airspace (a fixed-wing aircraft "
                "neither hovers, jumps nor leaves the lattice)",
}
#: The parts of each property, each decided on its own (the verdict rule counts engines per
#: part): termination is no stuck state (deadlock) and arrival within H (livelock).
PARTS = {"exclusivity": ("exclusivity",), "termination": ("no-stuck", "arrival"),
         "legality": ("legality",)}
PART_STATEMENTS = {
    "no-stuck": "no aircraft is ever left without a legal next cell (no deadlock)",
    "arrival": "every aircraft arrives within H cell times of its first entry attempt "
               "(no livelock)",
}

#: Every kind of event a trace records (the document's "Events"); an event's code in the
#: kernel's log is its index here.
EVENTS = ("appear", "enter", "reserve", "pre-empted", "wait", "arrive", "stuck", "late",
          "cell-clash", "edge-clash", "illegal-move", "left-lattice")
APPEAR, ENTER, RESERVE, PREEMPTED, WAIT, ARRIVE = range(6)
STUCK, LATE, CELL_CLASH, EDGE_CLASH, ILLEGAL_MOVE, LEFT_LATTICE = range(6, 12)
#: The status of a play that ended with everyone arrived (not an event).
OK = -1
#: The violation kinds (a play stops at the first) and the property each breaks.
VIOLATIONS = {"stuck": "termination", "late": "termination", "cell-clash": "exclusivity",
              "edge-clash": "exclusivity", "illegal-move": "legality",
              "left-lattice": "legality"}
#: The same by event code.
PROPERTY_OF = {EVENTS.index(k): p for k, p in VIOLATIONS.items()}
#: The violation kinds of each property, and of termination's two parts.
KINDS = {p: tuple(k for k, v in VIOLATIONS.items() if v == p) for p in PROPERTIES}
PART_KINDS = {"no-stuck": ("stuck",), "arrival": ("late",)}
#: The kinds the monitor sees at an entry (R1, R7): exclusivity's and legality's.
MONITOR_KINDS = KINDS["exclusivity"] + KINDS["legality"]

#: The phases of an aircraft between events (the document's "State between events"): waiting
#: to enter (a regular before its departure, the intruder before it gets in), flying, arrived.
PHASES = ("waiting", "flying", "arrived")
WAITING, FLYING, ARRIVED = range(3)


@dataclass(frozen=True)
class TimingView:
    """The tick view of time of a protocol file: ``q`` ticks per cell time, the horizon H
    (``horizon_cells``) and whether reservations are released early.

    Built once when the protocol file is loaded (``Protocol.ticks``); an encoding that counts
    time at another scale (the inductions) takes :meth:`at` its own ``q``, so the early-release
    offset is derived by the one rule everywhere."""

    q: int
    horizon_cells: int
    early_release: bool

    @property
    def h(self) -> int:
        """The horizon H in ticks."""
        return self.horizon_cells * self.q

    @property
    def e(self) -> int:
        """The early-release offset E = ⌊Q/2⌋ ticks (0 with ``release = "on-exit"``)."""
        return self.q // 2 if self.early_release else 0

    def at(self, q: int) -> TimingView:
        """The same timing counted in ``q`` ticks per cell time."""
        return TimingView(q, self.horizon_cells, self.early_release)
