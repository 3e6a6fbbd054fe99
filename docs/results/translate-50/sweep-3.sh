#!/bin/bash
cd "$(dirname "$0")"
run() { # method domain
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --out emb-$2-$3 > emb-$2-$3.log 2>&1
  echo "$(date +%T) emb $1 $2 rc=$?" >> sweep.done
}
for d in grippers hanoi rearrangement; do run llm-p-fd,llm-p-ff $d llmp; done
for d in grippers hanoi rearrangement; do run isr-llm $d isr; done
