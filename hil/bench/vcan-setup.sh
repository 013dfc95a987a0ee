#!/usr/bin/env sh
# Create the bench's virtual CAN interface (needs root and a kernel with the vcan module).
# Usage: sudo hil/bench/vcan-setup.sh [NAME]   (default vcan0); then, in two shells:
#   shuttle-hil ecu   --interface socketcan --channel vcan0 --strategy vdclink
#   shuttle-hil plant --interface socketcan --channel vcan0 --cycle manhattan
set -eu
NAME="${1:-vcan0}"
modprobe vcan
if ! ip link show "$NAME" >/dev/null 2>&1; then
    ip link add dev "$NAME" type vcan
fi
ip link set up "$NAME"
ip -details link show "$NAME"
