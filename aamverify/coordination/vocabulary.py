"""What every decision about coordination must agree on, in one place.

``docs/coordination.md`` states the rules C1–C6 of the discrete abstraction; each encoding — the
reference semantics (:mod:`.abstraction`), the explicit exploration (:mod:`.explicit`), the Z3
and CP-SAT checks (:mod:`.z3_engine`, :mod:`.cpsat_engine`) — labels the code of each rule with
its label. The properties, the phases of an aircraft and the event kinds of a flight's log (the
mapping, :mod:`.mapping`) are defined here once and imported by all of them.
"""

from __future__ import annotations

__all__ = ["ARRIVED", "CLEARED", "EVENTS", "PHASES", "PROPERTIES", "RULES", "STATEMENTS",
           "UNCLEARED"]

#: The document's rules, each in one line (the document states them in full).
RULES = {
    "C1": "order: one strict priority order over the aircraft, fixed at departure; it changes "
          "only by arrivals (an arrived aircraft leaves it)",
    "C2": "rounds: in each round every aircraft not arrived takes one step, all deciding from "
          "the same snapshot; a step moves it at most one cell closer",
    "C3": "admission: an uncleared aircraft at the hold boundary (or inside it) is cleared "
          "only when no aircraft of higher priority bound for its destination is unarrived; "
          "else it holds",
    "C4": "leader: the highest-priority unarrived aircraft progresses (one cell closer, "
          "cleared, or arrives) unless it spends one of its forced manoeuvres",
    "C5": "others: any other aircraft may progress, stay or be pushed back (never beyond "
          "reach_cells; while uncleared never closer than the hold boundary, unless the file "
          "has uncleared = \"anywhere\")",
    "C6": "arrival: a cleared aircraft at distance 0 arrives at its next step and leaves "
          "(destinations are sinks)",
}

PROPERTIES = ("exclusivity", "arrival")
STATEMENTS = {
    "exclusivity": "no two unarrived aircraft bound for one destination are cleared into it at "
                   "once (a later one keeps clear until the earlier has arrived)",
    "arrival": "every aircraft arrives within the stated bound of rounds (cell times): no "
               "timeout chain, whatever the DAA does to the aircraft that are not the leader",
}

#: The phases of an aircraft: uncleared (flying, or holding at the hold boundary), cleared into
#: its destination, arrived.
PHASES = ("uncleared", "cleared", "arrived")
UNCLEARED, CLEARED, ARRIVED = range(3)

#: The events of a flight's coordination log that the mapping reads: departure (with the
#: aircraft's priority rank and destination), reaching the hold boundary and holding, being
#: cleared into the destination, arrival, a forced manoeuvre of the leader (its resume track
#: in a band), and a change of the priority order (a seeded fault's).
EVENTS = ("depart", "hold", "clear", "arrive", "forced", "reorder")
