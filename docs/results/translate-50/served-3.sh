#!/bin/bash
cd "$(dirname "$0")"
run() { # method domain tag
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm openai --llm-url http://127.0.0.1:18080/v1 --model smollm2 --llm-timeout 600 \
    --out srv-$2-$3 > srv-$2-$3.log 2>&1
  echo "$(date +%T) srv $1 $2 rc=$?" >> sweep.done
}
run plahx rearrangement plahx
for d in blocks grippers hanoi rearrangement; do run llm-p-fd,llm-p-ff $d llmp; done
for d in grippers hanoi rearrangement blocks; do run isr-llm $d isr; done
