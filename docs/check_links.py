#!/usr/bin/env python3
"""Checks every relative link in README.md, docs/*.md, wasm/README.md and prompts/README.md: the file
exists, and a #anchor names a heading of the target (GitHub's heading ids). Exit 1 on a broken link.

    python3 docs/check_links.py
"""
import re, os, sys, glob
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
files = ['README.md', 'wasm/README.md', 'prompts/README.md'] + sorted(glob.glob('docs/*.md', root_dir=root))
def slugs(path):
    out = set(); in_code = False
    for line in open(path):
        if line.startswith('```'): in_code = not in_code; continue
        if in_code: continue
        m = re.match(r'^(#{1,6})\s+(.*?)\s*$', line)
        if m:
            t = m.group(2).lower()
            t = re.sub(r'[^\w\- ]', '', t)  # keep letters, digits, _, -, space
            out.add(t.replace(' ', '-'))
    return out
bad = 0; n = 0
for f in files:
    p = os.path.join(root, f); in_code = False
    for i, line in enumerate(open(p), 1):
        if line.startswith('```'): in_code = not in_code; continue
        if in_code: continue
        for m in re.finditer(r'\[[^\]]*\]\(([^)\s]+)\)', line):
            t = m.group(1)
            if re.match(r'[a-z]+:', t): continue
            n += 1
            path, _, anchor = t.partition('#')
            target = os.path.normpath(os.path.join(os.path.dirname(p), path)) if path else p
            if not os.path.exists(target):
                print(f'{f}:{i}: missing {t}'); bad += 1; continue
            if anchor:
                if os.path.isdir(target) or not target.endswith('.md'):
                    print(f'{f}:{i}: anchor on non-md {t}'); bad += 1
                elif anchor not in slugs(target):
                    print(f'{f}:{i}: no heading #{anchor} in {path or f}'); bad += 1
print(f'{n} relative links checked, {bad} broken'); sys.exit(1 if bad else 0)
