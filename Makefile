# The two commands (see README): `make demo` runs the end-to-end demonstration, `make test` the suite.
# Both bootstrap what they need first (venv, pinned wheels, colcon build of both packages).
.PHONY: demo test bootstrap results clean

demo: bootstrap
	@scripts/with_env.sh python -m bt_learner_ros.demo

test: bootstrap
	@scripts/with_env.sh python -m pytest

bootstrap:
	@bash scripts/bootstrap.sh

# docs/results.md: the default in new scenes, our Tables 1-4 next to the paper's (the page says how long it took)
results: bootstrap
	@scripts/with_env.sh python scripts/make_results.py

clean:
	rm -rf build install log .venv
