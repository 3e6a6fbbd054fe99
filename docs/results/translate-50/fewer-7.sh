#!/bin/bash
# Seventh round: fewer facts to write, off and on, and the completion cache missed then hit, embedded,
# the first 20 tasks of each domain's 50-task benchmark (grammar on, one repair round, as the sweeps).
cd "$(dirname "$0")"
./plahx-bin bench translate --bench g-blocks g-grippers g-hanoi g-rearrangement --methods plahx --count 20 \
  --grammar on --fewer-facts-runs off,on --cache-check 2 --repair 1 --k-sweep 0 --speed 0 --llm-threads 1 \
  --llm-timeout 600 --resume --out emb-fewer >> emb-fewer.log 2>&1
echo "$(date +%T) emb plahx fewer-facts off,on rc=$?" >> sweep.done
