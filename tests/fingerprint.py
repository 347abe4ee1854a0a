"""What the decomposition and the GCS planner decide on a Table III row, as plain data: the test of
machine independence runs it in a process with another BLAS kernel (``python tests/fingerprint.py 1/150``
prints it as JSON) and compares."""

from __future__ import annotations

import json
import sys

from uamlit.data.buildings import load_buildings
from uamlit.data.scenarios import table3_scenarios
from uamlit.pipeline import PlanConfig, decompose_regions, plan_candidates, prepare


def stages_fingerprint(row: str, buildings=None) -> dict:
    """Region counts, the seeds' fates, the candidates' region sequences and times of row ``origin/altitude``."""
    s = next(s for s in table3_scenarios() if f"{s.origin_id}/{s.altitude_m:g}" == row)
    p = prepare(s, buildings if buildings is not None else load_buildings(None))
    d = decompose_regions(p)
    g = plan_candidates(p, d, PlanConfig())
    return {"regions": len(d.regions), "seeds_used": d.seeds_used, "seeds_covered": d.seeds_covered,
            "discarded": d.regions_discarded, "coverage": d.coverage, "relaxation_s": g.relaxation_value_s,
            "candidates": [list(c.region_ids) for c in g.candidates], "times_s": [c.time_s for c in g.candidates]}


if __name__ == "__main__":
    print(json.dumps({row: stages_fingerprint(row) for row in sys.argv[1:]}))
