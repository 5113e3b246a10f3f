#!/usr/bin/env bash
# lcm-spy with this project's types. Debian's /usr/bin/lcm-spy passes
# -Xincgc, which JDK 17 refuses, so start the Spy class directly.
#   tools/spy.sh [--lcm-url=URL]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
jar="$here/build/share/java/hil_types.jar"
[ -f "$jar" ] || { echo "spy: $jar missing: run 'make java' first" >&2; exit 1; }
exec java -Djava.net.preferIPv4Stack=true -Xmx256m \
  -cp "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$jar" lcm.spy.Spy "$@"
