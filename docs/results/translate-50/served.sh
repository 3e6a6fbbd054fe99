#!/bin/bash
for d in blocks grippers; do
  /work/tr/plahx-bin2 bench translate --bench g-$d --methods plahx --count 50 --grammar on,off --repair 1 \
    --k-sweep 0 --speed 0 --llm openai --llm-url http://127.0.0.1:18080/v1 --model smollm2 --llm-timeout 600 \
    --out srv-$d > srv-$d.log 2>&1
  echo "$d rc=$?" >> served.done
done
