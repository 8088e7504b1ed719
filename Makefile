# Convenience targets; every one sets up .venv first (tools/bootstrap.sh).
.PHONY: run test bench soak docs slow

run:
	./run.sh

test:
	./test.sh

# The benchmark suite (a few minutes on 2 cores); figures go to benchmarks/RESULTS.md by hand.
bench:
	tools/bootstrap.sh test
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_core.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_ensemble.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_analysis.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_nodes.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_campaign.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_latency.py 20
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_ros2_cli.py
	.venv/bin/python benchmarks/bench_compile.py

# Ten minutes of real time at 1 kHz with recorder, analyzer and a latency probe, 200 Hz ticks
# (not part of CI).
soak:
	tools/bootstrap.sh test
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_soak.py

# The whole suite as a slow machine runs it (both workers and a busy loop on one core).
slow:
	tools/slow_machine.sh

# Regenerate the validation report and the shipped campaigns' reports.
docs:
	tools/bootstrap.sh test
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python docs/make_validation.py
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python docs/make_campaigns.py
