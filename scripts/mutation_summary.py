"""Count mutmut's verdicts (after ``mutmut run``) and list every mutant that was not killed."""

from __future__ import annotations

import collections
import subprocess
import sys

out = subprocess.run(["mutmut", "results", "--all", "true"], capture_output=True, text=True, check=False).stdout
verdicts = collections.Counter()
left = collections.defaultdict(list)
for line in out.splitlines():
    if ":" not in line:
        continue
    name, verdict = (part.strip() for part in line.rsplit(":", 1))
    verdicts[verdict] += 1
    if verdict != "killed":
        left[verdict].append(name)
total = sum(verdicts.values())
print(f"mutants: {total}  " + "  ".join(f"{v}: {n}" for v, n in sorted(verdicts.items())))
for verdict, names in sorted(left.items()):
    print(f"\n{verdict} ({len(names)}):")
    for name in names:
        print(f"  {name}")
sys.exit(0 if total else 1)
