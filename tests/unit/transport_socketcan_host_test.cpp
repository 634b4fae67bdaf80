// SocketCAN pieces that run without CAN in the kernel: descriptor ownership, argument checks and
// clean failures. The real-socket tests are tests/vm/socketcan_vm_test.cpp (run in qemu).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cerrno>

#include "ecompass/transport/socketcan.hpp"

using namespace ecompass::transport;

namespace {
int open_fds() {
  int n = 0;
  for (int fd = 0; fd < 1024; ++fd)
    if (fcntl(fd, F_GETFD) != -1) ++n;
  return n;
}
}  // namespace

TEST(SocketCanHost, FileDescriptorClosesAndMoves) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  {
    FileDescriptor a(fds[0]);
    FileDescriptor b(std::move(a));
    EXPECT_FALSE(a.valid());
    EXPECT_EQ(b.get(), fds[0]);
    FileDescriptor c;
    c = std::move(b);
    EXPECT_EQ(c.get(), fds[0]);
  }
  EXPECT_EQ(fcntl(fds[0], F_GETFD), -1);  // closed
  EXPECT_EQ(errno, EBADF);
  FileDescriptor d(fds[1]);
  EXPECT_EQ(d.release(), fds[1]);
  EXPECT_EQ(close(fds[1]), 0);  // released: still ours to close
}

TEST(SocketCanHost, OpenFailsCleanlyAndLeaksNoDescriptor) {
  const int before = open_fds();
  ReceiverOptions o;
  o.interface = "vcan_does_not_exist";
  std::string err;
  err = SocketCanReceiver::open(o).error();
  EXPECT_FALSE(err.empty()) << "opened where it should fail";
  SenderOptions so;
  so.interface = "vcan_does_not_exist";
  so.fd_frames = true;
  std::string err2;
  err2 = SocketCanSender::open(so).error();
  EXPECT_FALSE(err2.empty()) << "opened where it should fail";
  o.interface = "a_name_much_too_long_for_ifnamsiz";
  std::string err3;
  err3 = SocketCanReceiver::open(o).error();
  EXPECT_FALSE(err3.empty()) << "opened where it should fail";
  EXPECT_EQ(open_fds(), before) << "a descriptor leaked on an error path";
  // Without AF_CAN the message says so; with it, the interface is named.
  EXPECT_TRUE(err.find("Address family not supported") != std::string::npos ||
              err.find("vcan_does_not_exist") != std::string::npos)
      << err;
}

TEST(SocketCanHost, InterfaceGoneErrors) {
  EXPECT_TRUE(socketcan::is_interface_gone(ENETDOWN));
  EXPECT_TRUE(socketcan::is_interface_gone(ENODEV));
  EXPECT_FALSE(socketcan::is_interface_gone(EAGAIN));
  EXPECT_FALSE(socketcan::is_interface_gone(EINVAL));
}
