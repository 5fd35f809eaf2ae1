import csv, sys
from pathlib import Path
def rows(d):
    with open(d / "progress.csv") as f:
        return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in csv.DictReader(f)]
ok = True
for b in sorted(Path("/work/ident/before").iterdir()):
    a = Path("/work/ident/after") / b.name
    rb, ra = rows(b), rows(a)
    keys = sorted(set(rb[0]) & set(ra[0]))
    only = sorted(set(rb[0]) ^ set(ra[0]))
    same = [{k: r[k] for k in keys} for r in rb] == [{k: r[k] for k in keys} for r in ra]
    ev = [r.get("eval/success_rate") for r in rb if r.get("eval/success_rate")]
    evp = [r.get("eval_policy/success_rate") for r in rb if r.get("eval_policy/success_rate")]
    print(f"{b.name}: rows {len(rb)}/{len(ra)}, {len(keys)} shared columns identical: {same}; "
          f"columns on one side only: {only}; eval (planning) {ev}, policy alone {evp}")
    ok &= same and len(rb) == len(ra)
print("IDENTICAL" if ok else "DIFFERENT")
