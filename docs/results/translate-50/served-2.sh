#!/bin/bash
cd "$(dirname "$0")"  # beside g-D/ (plahx bench generate --domain D --count 50 --seed 5 --out g-D) and plahx-bin
run() {
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm openai --llm-url http://127.0.0.1:18080/v1 --model smollm2 --llm-timeout 600 \
    --out srv-$2-$1 > srv-$2-$1.log 2>&1
  echo "$(date +%T) srv $1 $2 rc=$?" >> sweep.done
}
for d in hanoi rearrangement; do run plahx $d; done
for d in blocks grippers hanoi rearrangement; do run llm-p-fd,llm-p-ff $d; done
for d in blocks grippers hanoi rearrangement; do run isr-llm $d; done
