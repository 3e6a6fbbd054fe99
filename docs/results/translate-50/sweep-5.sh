#!/bin/bash
# Embedded default, fifth round: goes on from the stopped rows with --resume, then the next LLM-P row.
cd "$(dirname "$0")"  # beside g-D/ (plahx bench generate --domain D --count 50 --seed 5 --out g-D) and plahx-bin
run() { # method domain tag
  ./plahx-bin bench translate --bench g-$2 --methods $1 --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm-threads 1 --llm-timeout 600 --resume --out emb-$2-$3 >> emb-$2-$3.log 2>&1
  echo "$(date +%T) emb $1 $2 rc=$?" >> sweep.done
}
run llm-p-fd,llm-p-ff hanoi llmp
run llm-p-fd,llm-p-ff rearrangement llmp
run isr-llm grippers isr
