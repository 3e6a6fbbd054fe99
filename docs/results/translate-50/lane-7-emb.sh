#!/bin/bash
# Seventh round, first lane: the last 9 embedded ISR-LLM Rearrangement tasks, then ISR-LLM on served
# Rearrangement through a second server (server.py on port 18081).
cd "$(dirname "$0")"
./row.sh emb isr-llm rearrangement emb-rearrangement-isr
PORT=18081 ./row.sh srv isr-llm rearrangement srv-rearrangement-isr
