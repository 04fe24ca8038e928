# The two commands of the README, plus a few for developers.
#   make demo   - installs what is missing, builds (Release) and runs the main job
#   make test   - installs what is missing, builds and runs every test
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
CTEST_ARGS ?=

.PHONY: all deps configure build demo test sanitize sanitize-configure docs fuzz clean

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

# One instrumented configuration serves the sanitizer tests and the fuzzers: clang (its UBSan
# compiles this code about 4x faster than GCC's), ASan + UBSan, libFuzzer coverage
# (fuzzer-no-link) inside the library, no renderer (its tests are left out of the run anyway).
SANITIZE_BUILD ?= build-sanitize
SANITIZE_CMAKE_FLAGS = -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DCOMOCAP_SANITIZE=ON -DCOMOCAP_FUZZ=ON -DCOMOCAP_BUILD_RENDER=OFF

sanitize:
	@$(MAKE) --no-print-directory test BUILD=$(SANITIZE_BUILD) CMAKE_FLAGS="$(SANITIZE_CMAKE_FLAGS)" CTEST_ARGS="-LE 'install|nosanitize|render|slow-under-asan|bench'"

sanitize-configure:
	@$(MAKE) --no-print-directory configure BUILD=$(SANITIZE_BUILD) CMAKE_FLAGS="$(SANITIZE_CMAKE_FLAGS)"

fuzz:
	@scripts/fuzz.sh

docs: deps
	@scripts/build-docs.sh

clean:
	rm -rf build build-sanitize build-tsan build-fuzz build.configure.log build-sanitize.configure.log build-tsan.configure.log
