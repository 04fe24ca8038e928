# The two commands of the README, plus a few for developers.
#   make demo   - installs what is missing, builds (Release) and runs the main job
#   make test   - installs what is missing, builds and runs every test
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
CTEST_ARGS ?=

.PHONY: all deps configure build demo test sanitize docs fuzz clean

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS) > $(BUILD).configure.log 2>&1 || (cat $(BUILD).configure.log; exit 1)

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

demo: build
	@scripts/demo.sh $(BUILD)

test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 600 $(CTEST_ARGS)

sanitize:
	@$(MAKE) --no-print-directory test BUILD=build-sanitize CMAKE_FLAGS="-DCOMOCAP_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo" CTEST_ARGS="-LE 'install|nosanitize|render|slow-under-asan|bench'"

docs: deps
	@scripts/build-docs.sh

clean:
	rm -rf build build-sanitize build-fuzz build.configure.log build-sanitize.configure.log
