#!/bin/bash
# One row of the 50-task sweeps, going on from OUT/results.jsonl (--resume):
#   row.sh emb|srv METHODS DOMAIN OUT
# Run beside g-DOMAIN/ (plahx bench generate --domain DOMAIN --count 50 --seed 5 --out g-DOMAIN)
# and plahx-bin; `srv` asks the xllamacpp server of server.py on 127.0.0.1:${PORT:-18080}
# (PORT=18081 for a second server, so that two served rows can run side by side).
cd "$(dirname "$0")"
backend=$1 methods=$2 domain=$3 out=$4
case $backend in
  emb) llm=(--llm-threads 1) ;;
  srv) llm=(--llm openai --llm-url http://127.0.0.1:${PORT:-18080}/v1 --model smollm2) ;;
  *) echo "usage: row.sh emb|srv METHODS DOMAIN OUT" >&2; exit 2 ;;
esac
./plahx-bin bench translate --bench "g-$domain" --methods "$methods" --count 50 --grammar on,off \
  --repair 1 --k-sweep 0 --speed 0 "${llm[@]}" --llm-timeout 600 --resume --out "$out" >> "$out.log" 2>&1
echo "$(date +%T) $backend $methods $domain rc=$?" >> sweep.done
