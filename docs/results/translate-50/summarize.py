import json,sys,collections
rows=[json.loads(l) for l in open(sys.argv[1])]
by=collections.defaultdict(list)
for r in rows: by[(r['domain'],r['method'])].append(r)
classes=['syntax_error','semantic_error','plan_invalid','success','context_overflow','domain_drift']
print('| domain | method | n | first-shot success | final success | final classes (syntax/semantic/plan-invalid/success/overflow/drift) | first-shot classes | mean prompt tokens | mean total tokens | mean s/task |')
print('|---|---|---|---|---|---|---|---|---|---|')
for (d,m),v in by.items():
    n=len(v)
    fc=collections.Counter(r['class'] for r in v); ff=collections.Counter(r['first_shot'] for r in v)
    print(f"| {d} | {m} | {n} | {ff['success']} | {fc['success']} | {'/'.join(str(fc[c]) for c in classes)} | {'/'.join(str(ff[c]) for c in classes)} | {sum(r['prompt_tokens'] for r in v)/n:.0f} | {sum(r['total_tokens'] for r in v)/n:.0f} | {sum(r['seconds'] for r in v)/n:.1f} |")
