#!/bin/bash
# Sixth round, embedded lane: ISR-LLM on Hanoi, then the 13 missing ISR-LLM Blocks tasks, with --resume.
cd "$(dirname "$0")"
emb() { ./plahx-bin bench translate --bench g-$1 --methods isr-llm --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --resume --out $2 >> $2.log 2>&1
  echo "$(date +%T) emb isr-llm $1 rc=$?" >> sweep.done; }
emb hanoi emb-hanoi-isr
emb blocks emb-blocks
emb rearrangement emb-rearrangement-isr
