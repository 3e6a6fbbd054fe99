#!/bin/bash
# Sixth round, embedded lane: ISR-LLM on Hanoi, then the 13 missing ISR-LLM Blocks tasks, then Rearrangement.
cd "$(dirname "$0")"
./row.sh emb isr-llm hanoi emb-hanoi-isr
./row.sh emb isr-llm blocks emb-blocks
./row.sh emb isr-llm rearrangement emb-rearrangement-isr
