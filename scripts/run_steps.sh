# Sourced by the multi-step experiment scripts: tests that let a rerun skip what is finished.
trained() {  # RUN STEPS: has RUN finished STEPS steps?
  $PY - "$1" "$2" <<'PYEOF'
import json, sys
from pathlib import Path
cfg = Path(sys.argv[1]) / "config.json"
done = cfg.is_file() and json.loads(cfg.read_text())["extra"].get("trained_steps") == int(sys.argv[2])
sys.exit(0 if done else 1)
PYEOF
}
