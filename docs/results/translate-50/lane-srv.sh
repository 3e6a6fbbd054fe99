#!/bin/bash
# Sixth round, served lane (server.py on 127.0.0.1:18080): LLM-P on Hanoi and Rearrangement, ISR-LLM on Hanoi.
cd "$(dirname "$0")"
./row.sh srv llm-p-fd,llm-p-ff hanoi srv-hanoi-llmp
./row.sh srv llm-p-fd,llm-p-ff rearrangement srv-rearrangement-llmp
./row.sh srv isr-llm hanoi srv-hanoi-isr
