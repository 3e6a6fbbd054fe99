#!/bin/bash
# ISR-LLM rows whose 6-shot prompt (domain and problem per shot) may exceed ℓ_max = 5000 on its own.
cd "$(dirname "$0")"
emb() { ./plahx-bin bench translate --bench g-$1 --methods isr-llm --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --resume --out emb-$1-isr >> emb-$1-isr.log 2>&1
  echo "$(date +%T) emb isr-llm $1 rc=$?" >> sweep.done; }
srv() { ./plahx-bin bench translate --bench g-$1 --methods isr-llm --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm openai --llm-url http://127.0.0.1:18080/v1 --model smollm2 --llm-timeout 600 \
    --resume --out srv-$1-isr >> srv-$1-isr.log 2>&1
  echo "$(date +%T) srv isr-llm $1 rc=$?" >> sweep.done; }
for d in hanoi rearrangement; do emb $d; done
for d in grippers hanoi rearrangement; do srv $d; done
