#!/usr/bin/env bash
# Where an HTTP estimate request's time goes: scripts/profile-server.sh http (server/README.md).
# Usage: scripts/profile-http.sh [CONCURRENCY] [SECONDS]   (defaults 64, 6)
exec bash "$(dirname "$0")/profile-server.sh" http "$@"
