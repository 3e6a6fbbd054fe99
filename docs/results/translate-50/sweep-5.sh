#!/bin/bash
# Embedded default, fifth round: goes on from the stopped rows with --resume, then the next LLM-P row.
cd "$(dirname "$0")"
./row.sh emb llm-p-fd,llm-p-ff hanoi emb-hanoi-llmp
./row.sh emb llm-p-fd,llm-p-ff rearrangement emb-rearrangement-llmp
./row.sh emb isr-llm grippers emb-grippers-isr
