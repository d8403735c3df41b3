"""Where the paper's lock-step run spends its loop, part by part: the run profiled (cProfile, every
function's own time) and the time summed by the part of the bench or library the function belongs to.
cProfile charges each Python call a little, so the shares lean towards the parts that make many small
calls (the bus, the codec); the ranking, not the exact share, is what this tells."""

import cProfile
import pstats
from collections import defaultdict

from hil.running.runner import run_scenario
from hil.scenario.library import find_scenario, load_scenario

PARTS = (  # (part, fragments of its functions' paths or, for C, names), the first that matches
    ("python-can's virtual bus (copies, queues, locks)", ("/can/", "/queue.py", "/threading.py", "/copy.py")),
    ("the codec (packing, E2E checks)", ("/hil/icd/", "hil.icd._framecodec")),
    ("the log's hand-off to the recorder", ("/hil/log/",)),
    ("the firmware", ("/firmware_model/",)),
    ("the FMU through fmpy and ctypes", ("/fmpy/", "ctypes")),
    ("the rig, the scheduler and the runner", ("/hil/plant/", "/hil/running/", "/hil/flight/", "/hil/judging/")),
    ("numpy", ("/numpy/",)),
)


def main() -> None:
    scenario = load_scenario(find_scenario("vadali_junkins_100deg"))
    run_scenario(scenario, None, log="none")  # warm-up: imports, the FMU built and unpacked
    profile = cProfile.Profile()
    profile.runcall(run_scenario, scenario, None, log="none")
    stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
    totals: dict[str, float] = defaultdict(float)
    for (path, _, function), (_, _, own, _, _) in stats.items():
        where = f"{path} {function}"  # a C function's path is "~", its name names its module
        part = next((name for name, marks in PARTS if any(m in where for m in marks)), "other (builtins, imports)")
        totals[part] += own
    whole = sum(totals.values())
    print(f"the paper's run, profiled: {whole:.3f} s of its functions' own time")
    for part, seconds in sorted(totals.items(), key=lambda item: -item[1]):
        print(f"  {part}: {seconds:.3f} s ({100 * seconds / whole:.0f} %)")


if __name__ == "__main__":
    main()
