#!/bin/bash
# Embedded default, 50 test instances per domain; PLAHX first (grammar on/off), then the baselines.
cd "$(dirname "$0")"  # beside g-D/ (plahx bench generate --domain D --count 50 --seed 5 --out g-D) and plahx-bin
run() { # method domain
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --out emb-$2-$1 > emb-$2-$1.log 2>&1
  echo "$(date +%T) emb $1 $2 rc=$?" >> sweep.done
}
for d in grippers rearrangement hanoi; do run plahx $d; done
for d in grippers rearrangement hanoi; do run llm-p-fd,llm-p-ff $d; done
for d in grippers rearrangement hanoi blocks; do run isr-llm $d; done
