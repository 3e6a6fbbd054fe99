#!/bin/bash
# Eighth round: Grippers' fewer facts again, after the invariant synthesis learned a part with two
# counted positions (an item's place: a room, the hand, or in front of a door of a room). Same
# settings as fewer-7.sh, Grippers only; off and on run side by side in the one command.
cd "$(dirname "$0")"
./plahx-bin bench translate --bench g-grippers --methods plahx --count 20 \
  --grammar on --fewer-facts-runs off,on --cache-check 0 --repair 1 --k-sweep 0 --speed 0 --llm-threads 1 \
  --llm-timeout 600 --no-cache --out emb-fewer-grippers >> emb-fewer-grippers.log 2>&1
echo "$(date +%T) emb plahx grippers fewer-facts off,on rc=$?" >> sweep.done
