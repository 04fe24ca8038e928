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

# The sanitizer configuration: GCC's ASan + UBSan (the numerics the tests were written against),
# at -O1 with line tables only (-g1): compiling this code at -O2 -g under GCC's UBSan takes about
# 2.5x as long, for the same checks; no renderer (its tests are left out of the run anyway).
SANITIZE_BUILD ?= build-sanitize
SANITIZE_CMAKE_FLAGS = -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOMOCAP_SANITIZE=ON -DCOMOCAP_BUILD_RENDER=OFF \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"

sanitize:
	@$(MAKE) --no-print-directory test BUILD=$(SANITIZE_BUILD) CMAKE_FLAGS='$(SANITIZE_CMAKE_FLAGS)' CTEST_ARGS="-LE 'install|nosanitize|render|slow-under-asan|bench'"

fuzz:
	@scripts/fuzz.sh

docs: deps
	@scripts/build-docs.sh

clean:
	rm -rf build build-sanitize build-tsan build-fuzz build.configure.log build-sanitize.configure.log build-tsan.configure.log
