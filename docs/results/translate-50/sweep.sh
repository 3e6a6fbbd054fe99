#!/bin/bash
# Embedded default, 50 test instances per domain, every method, grammar on/off, one repair round.
# The completion cache makes a killed run resumable: re-running replays finished completions.
for d in blocks grippers rearrangement hanoi; do
  /work/tr/plahx-bin bench translate --bench g-$d --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --out emb-$d > emb-$d.log 2>&1
  echo "$d rc=$?" >> sweep.done
done
