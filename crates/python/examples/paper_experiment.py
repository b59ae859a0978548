"""The paper's planar-arm experiment (Sect. 4.2): in-process, and as a CLI-style run folder."""

import sys
import tempfile

import skill_babbling as sb

exp = sb.experiments.planar_arm(dof=10)
b = exp.babbler(seed=1)
b.run(exp.plant, episodes=1000)
for name, err in exp.evaluate(b).items():
    print(f"{name}: median error {err['median'] * 100:.2f} cm over {err['count']} targets")

# The same run as `skill-babbling run planar-arm --seed 1 --out DIR`: settings, logs, skill.
out = sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="planar-arm-")
summary = sb.run_experiment("planar-arm", seed=1, episodes=1000, out=out, force=True)
print(f"run folder {out}: {summary['prototypes']} prototypes after {summary['episodes']} episodes")
skill = sb.load(out)
print("query (0.3, 0.5):", skill.query([0.3, 0.5])["error"], "m")
