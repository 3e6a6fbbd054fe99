#!/bin/bash
# Seventh round, second lane (server.py on 127.0.0.1:18080): ISR-LLM on served Blocks.
cd "$(dirname "$0")"
./row.sh srv isr-llm blocks srv-blocks-isr
