#!/usr/bin/env python3
# Compares two folders of scripts/fingerprint.sh (the binary before and after a change): every
# file of BASE the same bytes in HEAD, except the changes named in session 20's notes, which
# are allowed: options.csv's new last column (state), eval.json's new `route`, and a meta.json
# of `[]` (fixed and h-DQN) no longer written. Prints the counts; exits 1 on any other change.
#   scripts/compare-fingerprints.py logs/fp-old logs/fp-new
import json, os, sys
base, head = sys.argv[1], sys.argv[2]
same = diff = named = 0
for line in open(f'{base}/fingerprint.txt'):
    h, path = line.split(None, 1); path = path.strip()
    a, b = f'{base}/{path}', f'{head}/{path}'
    if not os.path.exists(b):
        if path.endswith('meta.json') and open(a).read().strip() == '[]':
            named += 1; continue
        print('MISSING', path); diff += 1; continue
    A, B = open(a, 'rb').read(), open(b, 'rb').read()
    if A == B:
        same += 1; continue
    if path.endswith('options.csv'):
        stripped = b'\n'.join(l.rsplit(b',', 1)[0] for l in B.split(b'\n') if l) + b'\n'
        if stripped == A: named += 1; continue
    if path.endswith('eval.json'):
        ea, eb = json.loads(A), json.loads(B); eb.pop('route', None)
        if ea == eb: named += 1; continue
    print('DIFF', path); diff += 1
print(f'{same} files the same, {named} differing only by the named changes, {diff} other differences')
sys.exit(1 if diff else 0)
