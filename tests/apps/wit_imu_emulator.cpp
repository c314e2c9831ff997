// wit_imu_emulator: a WIT-motion IMU (drivers/imu.hpp protocol) on a pseudo-terminal, for running
// `wheelleg run --imu` where no serial IMU exists (the can-vm.sh VM). Opens a pty, prints
// "ready PATH" (the slave device to give to --imu) on stdout, then writes one sample (0x51
// acceleration, 0x52 angular rate, 0x53 angle frames, 33 bytes) every 2 ms until SIGTERM /
// SIGINT: the sensor at rest and level (acceleration +1 g on z: raw 32768 / 16 = 2048; rates
// and angles 0; 25.00 degC). Writes that would block (nobody reading) are dropped, like a UART.
// --silent: the pty exists but nothing is ever written (an IMU wired but dead, or the wrong port).
#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "wheelleg/drivers/imu.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  const bool silent = argc == 2 && std::string(argv[1]) == "--silent";
  if (argc > 2 || (argc == 2 && !silent)) {
    std::fprintf(stderr, "usage: wit_imu_emulator [--silent]\n");
    return 2;
  }
  int master = -1, slave = -1;
  char name[256] = {};
  if (openpty(&master, &slave, name, nullptr, nullptr) != 0) {
    std::perror("wit_imu_emulator: openpty");
    return 1;
  }
  termios t{};
  tcgetattr(slave, &t);
  cfmakeraw(&t);
  tcsetattr(slave, TCSANOW, &t);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::printf("ready %s\n", name);
  std::fflush(stdout);
  using wheelleg::drivers::MakeWitFrame;
  std::vector<std::uint8_t> sample;
  for (const auto& f : {MakeWitFrame(0x51, 0, 0, 2048, 2500), MakeWitFrame(0x52, 0, 0, 0, 2500),
                        MakeWitFrame(0x53, 0, 0, 0, 0)}) {
    sample.insert(sample.end(), f.begin(), f.end());
  }
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (g_stop == 0) {
    if (!silent) (void)!write(master, sample.data(), sample.size());
    next.tv_nsec += 2'000'000;
    if (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  close(slave);
  close(master);
  return 0;
}
