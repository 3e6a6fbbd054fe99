#!/bin/bash
# ISR-LLM rows whose 6-shot prompt (domain and problem per shot) may exceed ℓ_max = 5000 on its own.
cd "$(dirname "$0")"
for d in hanoi rearrangement; do ./row.sh emb isr-llm $d emb-$d-isr; done
for d in grippers hanoi rearrangement; do ./row.sh srv isr-llm $d srv-$d-isr; done
