"""Re-check an exported plan file (``prove strategic --out``) without trusting the prover.

Each line names a scenario id and gives its plan and claimed objective. The audit re-derives
the scenario from the id, checks the plan with the plain-Python checker, and checks that the
claimed objective is the plan's. With ``z3=True`` it also checks every plan with the Z3 encoding
and re-proves every optimum above the lower bound with a fresh Z3 UNSAT query, per scenario and
without the symmetry reduction the prover used — an independent replay of the whole claim.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

from aamverify.errors import InputError
from aamverify.execution.pool import pool_map
from aamverify.scenarios import UniformFamily
from aamverify.strategic.encodings import z3_check_plan, z3_no_plan_within
from aamverify.strategic.plan import Plan, check_plan, lower_bound
from aamverify.verdict import Verdict

__all__ = ["AuditFinding", "PlanClaim", "audit", "audit_claim", "audit_summary", "read_plan_file"]


@dataclass(frozen=True)
class PlanClaim:
    """One line of a plan file."""

    line: int
    scenario_id: int
    paths: tuple[tuple[int, ...], ...]
    objective: int


def read_plan_file(path: str | Path, family: UniformFamily) -> list[PlanClaim]:
    """Parse a plan file; one InputError naming the file and line for anything malformed."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise InputError(f"{path}: cannot read the plan file ({err.strerror})") from None
    except UnicodeDecodeError as err:
        line = path.read_bytes()[:err.start].count(b"\n") + 1
        raise InputError(f"{path}:{line}: not UTF-8 text ({err.reason}): allowed JSON lines "
                         "as written by prove strategic --out") from None
    claims = []
    for n, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        where = f"{path}:{n}"
        try:
            row = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError(f"{where}: not JSON ({err.msg})") from None
        except ValueError as err:  # an integer of more than 4300 digits
            raise InputError(f"{where}: not readable JSON ({err}): allowed integers of "
                             "at most 4300 digits") from None
        if not isinstance(row, dict):
            raise InputError(f"{where}: expected a JSON object with scenario_id, paths, objective")
        sid, paths, objective = row.get("scenario_id"), row.get("paths"), row.get("objective")
        if not isinstance(sid, int) or isinstance(sid, bool) or not 0 <= sid < family.count:
            raise InputError(f"{where}: scenario_id {sid!r}: allowed 0..{family.count - 1}")
        if not (isinstance(paths, list) and paths and all(
                isinstance(p, list) and p and all(isinstance(c, int) and not isinstance(c, bool)
                                                  for c in p) for p in paths)):
            raise InputError(f"{where}: paths must be a non-empty list of lists of cell ids")
        if not isinstance(objective, int) or isinstance(objective, bool):
            raise InputError(f"{where}: objective {objective!r}: allowed an integer")
        claims.append(PlanClaim(n, sid, tuple(tuple(p) for p in paths), objective))
    if not claims:
        raise InputError(f"{path}: no plans in the file")
    return claims


@dataclass(frozen=True)
class AuditFinding:
    """What the audit concluded about one claim."""

    line: int
    scenario_id: int
    verdict: Verdict
    how: str  # "lower-bound", "z3-unsat", or "checked" (valid; optimality not audited)
    detail: str = ""


_FAMILY: dict = {}


def _init(family: UniformFamily, z3: bool) -> None:
    _FAMILY.update(family=family, z3=z3)


def audit_claim(claim: PlanClaim, family: UniformFamily | None = None,
                z3: bool | None = None) -> AuditFinding:
    """Audit one claim (see the module docstring)."""
    family = family or _FAMILY["family"]
    z3 = _FAMILY["z3"] if z3 is None else z3
    lattice = family.lattice
    scenario = family.unrank(claim.scenario_id)
    plan = Plan(claim.paths)

    def found(verdict: Verdict, how: str, detail: str = "") -> AuditFinding:
        return AuditFinding(claim.line, claim.scenario_id, verdict, how, detail)

    bad = check_plan(lattice, scenario, plan)
    if bad:
        return found(Verdict.COUNTEREXAMPLE, "checked", f"checker: {bad[0].detail}")
    if plan.objective != claim.objective:
        return found(Verdict.COUNTEREXAMPLE, "checked",
                     f"claimed objective {claim.objective}, plan has {plan.objective}")
    lb = lower_bound(lattice, scenario)
    if z3:
        broken = z3_check_plan(lattice, scenario, plan)
        if broken:
            return found(Verdict.COUNTEREXAMPLE, "checked", f"Z3: {broken[0]}")
    if plan.objective == lb:
        return found(Verdict.PROVED, "lower-bound")
    if not z3:
        return found(Verdict.PROVED, "checked", "valid; optimality not audited")
    answer = z3_no_plan_within(lattice, scenario, plan.objective - 1)
    if answer == "unsat":
        return found(Verdict.PROVED, "z3-unsat")
    if answer == "sat":
        return found(Verdict.COUNTEREXAMPLE, "z3-unsat",
                     f"Z3 finds a plan with objective < {plan.objective}")
    return found(Verdict.UNKNOWN, "z3-unsat", f"Z3 {answer}")


def audit(claims: list[PlanClaim], family: UniformFamily, z3: bool = False, workers: int = 1,
          progress: Callable[[int], None] | None = None) -> list[AuditFinding]:
    """Audit every claim, in parallel when ``workers > 1``; findings in file order."""
    findings = []
    with closing(pool_map(audit_claim, claims, workers, _init, (family, z3), chunksize=64)) as out:
        for finding in out:
            findings.append(finding)
            if progress:
                progress(1)
    return findings


def audit_summary(findings: list[AuditFinding], z3: bool) -> dict:
    """Counts a user reads, and the first findings that are not PROVED."""
    verdict = Verdict.combine(f.verdict for f in findings)
    return {
        "verdict": str(verdict),
        "plans": len(findings),
        "verdicts": {str(k): n for k, n in Counter(f.verdict for f in findings).items()},
        "established_by": dict(Counter(f.how for f in findings)),
        "property": "valid and optimal" if z3 else "valid, with the claimed objective",
        "z3": z3,
        "not_proved": [{"line": f.line, "scenario": f.scenario_id, "verdict": str(f.verdict),
                        "detail": f.detail} for f in findings if f.verdict != Verdict.PROVED][:20],
    }
