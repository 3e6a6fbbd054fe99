#!/bin/bash
# Served (xllamacpp on 127.0.0.1:18080, server.py), fifth round: goes on with --resume.
cd "$(dirname "$0")"
./row.sh srv llm-p-fd,llm-p-ff grippers srv-grippers-llmp
./row.sh srv llm-p-fd,llm-p-ff hanoi srv-hanoi-llmp
./row.sh srv llm-p-fd,llm-p-ff rearrangement srv-rearrangement-llmp
