import json,sys,collections
# One table row per (domain, method) of a bench translate results.jsonl.
rows=[json.loads(l) for l in open(sys.argv[1])]
by=collections.defaultdict(list)
for r in rows: by[(r['domain'],r['method'])].append(r)
classes=['syntax_error','semantic_error','plan_invalid','success','context_overflow','domain_drift']
print('| domain | method | n | first-shot success | final success | final classes (syntax/semantic/plan-invalid/success/overflow/drift) | first-shot classes | mean prompt tokens | mean completion tokens | mean total tokens | facts completed/task | mean s/task |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|')
for (d,m),v in by.items():
    n=len(v)
    mean=lambda k: sum(r.get(k) or 0 for r in v)/n
    fc=collections.Counter(r['class'] for r in v); ff=collections.Counter(r['first_shot'] for r in v)
    print(f"| {d} | {m} | {n} | {ff['success']} | {fc['success']} | {'/'.join(str(fc[c]) for c in classes)} | {'/'.join(str(ff[c]) for c in classes)} | {mean('prompt_tokens'):.0f} | {mean('completion_tokens'):.0f} | {mean('total_tokens'):.0f} | {mean('completed_facts'):.1f} | {mean('seconds'):.1f} |")
