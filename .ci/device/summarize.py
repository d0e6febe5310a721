#!/usr/bin/env python3
# Summarizes a device run: merges the stress shards (printed, and written to
# stress_gpu_merged.json beside them) and prints the skip tables as README markdown.
#   python3 .ci/device/summarize.py DIR
import json,sys,glob,os
d=sys.argv[1]
sh=[]
for f in sorted(glob.glob(d+'/stress_gpu_*.json')):
    if f.endswith('_merged.json'):
        continue
    if os.path.getsize(f)==0:
        print('no summary in', f, '(timed out or failed: see the .err beside it)')
        continue
    sh.append(json.load(open(f)))
if sh:
    w={'nonfinite':sum(s['worst']['nonfinite'] for s in sh),
       'outside_domain_dp':max(s['worst']['outside_domain_dp'] for s in sh),
       'inside_obstacle_dp':max(s['worst']['inside_obstacle_dp'] for s in sh),
       'density_ratio_max':max(s['worst']['density_ratio_max'] for s in sh),
       'density_ratio_min':min(s['worst']['density_ratio_min'] for s in sh),
       'energy_ratio':max(s['worst']['energy_ratio'] for s in sh)}
    tot={'backend':'gpu','cases':sum(s['cases'] for s in sh),'failures':sum(s['failures'] for s in sh),
         'failed_seeds':sum((s['failed_seeds'] for s in sh),[]),'steps':sum(s['steps'] for s in sh),'worst':w,
         'escapes':sum(s['escapes'] for s in sh),'rollbacks':sum(s['rollbacks'] for s in sh),'shards':sh}
    print(json.dumps({k:v for k,v in tot.items() if k!='shards'}))
    json.dump(tot,open(os.path.join(d,'stress_gpu_merged.json'),'w'),indent=1)
for f in sorted(glob.glob(d+'/skip_gpu_*.jsonl')):
    rows=[json.loads(l) for l in open(f) if l.strip().startswith('{')]
    if not rows: continue
    print('\n',f)
    print('| variant | particles | boundary | ms/step (median) | fastest … slowest round | vs | ratio (median) | ratio (fastest) | stages | dispatches |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    th=lambda x: f"{x:,}".replace(',', ' ')
    for r in rows:
        print(f"| {r['variant']} | {th(r['particles'])} | {th(r['boundary'])} | {r['ms_per_step']:.3f} | {r['ms_min']:.3f} … {r['ms_max']:.3f} | {r['reference']} | {r['ratio']:.3f} | {r['ratio_min']:.3f} | {r['stages']} | {r['dispatches']} |")
