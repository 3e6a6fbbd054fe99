#!/bin/bash
# Sixth round, served lane (xllamacpp on 127.0.0.1:18080, server.py): LLM-P on Hanoi and Rearrangement, with --resume.
cd "$(dirname "$0")"
run() { # method domain tag
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm openai --llm-url http://127.0.0.1:18080/v1 --model smollm2 --llm-timeout 600 \
    --resume --out srv-$2-$3 >> srv-$2-$3.log 2>&1
  echo "$(date +%T) srv $1 $2 rc=$?" >> sweep.done
}
run llm-p-fd,llm-p-ff hanoi llmp
run llm-p-fd,llm-p-ff rearrangement llmp
run isr-llm hanoi isr
