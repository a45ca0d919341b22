#include "scanmesh/sim/modbus_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

using Clock = std::chrono::steady_clock;

/// One pty: its master, the slave's path and a descriptor on the slave the simulator keeps open so the
/// line stays up (and raw) while no device opens it.
struct Pty {
  int master = -1;
  int hold = -1;
  std::string path;

  Pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0) throw Error(fmt::format("simulator: posix_openpt failed: {}", std::strerror(errno)));
    std::array<char, 128> name{};
    if (grantpt(master) != 0 || unlockpt(master) != 0 || ptsname_r(master, name.data(), name.size()) != 0) {
      close(master);
      throw Error(fmt::format("simulator: cannot set up a pty: {}", std::strerror(errno)));
    }
    path = name.data();
    hold = open(path.c_str(), O_RDWR | O_NOCTTY);
    termios tio{};
    if (hold < 0 || tcgetattr(hold, &tio) != 0) {
      if (hold >= 0) close(hold);
      close(master);
      throw Error(fmt::format("simulator: cannot open {}: {}", path, std::strerror(errno)));
    }
    cfmakeraw(&tio);
    tcsetattr(hold, TCSANOW, &tio);
    termios mtio{};
    if (tcgetattr(master, &mtio) == 0) {
      cfmakeraw(&mtio);
      tcsetattr(master, TCSANOW, &mtio);
    }
  }
  ~Pty() {
    if (hold >= 0) close(hold);
    if (master >= 0) close(master);
  }
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
};

bool write_all(int fd, const std::uint8_t* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

struct ModbusServer::Impl {
  MotionSim& sim;
  int unit;
  bool rtu = false;
  int baud = 115200;
  char parity = 'E';
  modbus_t* ctx = nullptr;
  modbus_mapping_t* mapping = nullptr;
  int listen_fd = -1;
  std::uint16_t bound_port = 0;
  std::vector<int> clients;
  std::vector<MotionSim::Master> client_ids;  ///< parallel to clients: each connection is its own master
  MotionSim::Master next_client_id = 1;
  MotionSim::Master master = 1;  ///< the master of the request being handled (the RTU line has one)
  std::unique_ptr<Pty> server_end, client_end;
  std::atomic<bool> stop{false};
  std::atomic<int> corrupt_replies{0};
  std::atomic<std::uint64_t> request_count{0};
  mutable std::mutex log_mutex;
  std::deque<ModbusServer::Write> write_log;  // guarded by log_mutex
  Clock::time_point dead_until{};
  std::thread worker, relay;

  Impl(MotionSim& s, int u) : sim(s), unit(u) {}

  ~Impl() {
    stop = true;
    if (worker.joinable()) worker.join();
    if (relay.joinable()) relay.join();
    for (const int c : clients) close(c);
    if (listen_fd >= 0) close(listen_fd);
    if (ctx != nullptr) {
      if (rtu) modbus_close(ctx);
      modbus_free(ctx);
    }
    if (mapping != nullptr) modbus_mapping_free(mapping);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void listen_tcp() {
    listen_fd = modbus_tcp_listen(ctx, 8);
    if (listen_fd < 0)
      throw Error(
          fmt::format("simulator: cannot listen on 127.0.0.1:{}: {}", bound_port, modbus_strerror(errno)));
    sockaddr_in addr{};
    socklen_t len = sizeof addr;
    getsockname(listen_fd, reinterpret_cast<sockaddr*>(&addr), &len);
    bound_port = ntohs(addr.sin_port);
  }

  void sleep_interruptible(int ms) {
    const auto until = Clock::now() + std::chrono::milliseconds(ms);
    while (!stop && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }

  enum class Outcome : std::uint8_t { done, drop_connection };

  Outcome handle(const std::uint8_t* query, int length) {
    ++request_count;
    const int h = modbus_get_header_length(ctx);
    if (length < h + 5) return Outcome::done;
    if (Clock::now() < dead_until) return Outcome::done;  // the line is dead: nothing answers
    const std::uint8_t function = query[h];
    const auto word_at = [&](int i) { return static_cast<std::uint16_t>((query[i] << 8U) | query[i + 1]); };
    const std::uint16_t address = word_at(h + 1);
    std::uint16_t count = 1;
    if (function == 0x03 || function == 0x10) count = word_at(h + 3);
    if (function != 0x03 && function != 0x06 && function != 0x10) {
      modbus_reply_exception(ctx, query, motion::exception_code::illegal_function);
      return Outcome::done;
    }
    if (function != 0x03) log_write(query, length, h, function, address, count);
    if (const auto fault = sim.take_wire_fault(function, address, count)) {
      switch (fault->kind) {
        case MotionFaultKind::no_reply:
          return Outcome::done;
        case MotionFaultKind::exception:
          modbus_reply_exception(ctx, query, fault->code);
          return Outcome::done;
        case MotionFaultKind::disconnect:
          dead_until = Clock::now() + std::chrono::milliseconds(fault->duration_ms);
          return Outcome::drop_connection;
        case MotionFaultKind::slow_reply:
          sleep_interruptible(fault->delay_ms);
          break;
        case MotionFaultKind::crc_error:
          if (rtu) ++corrupt_replies;
          break;
        default:
          break;
      }
    }
    std::uint8_t code = 0;
    if (function == 0x03) {
      if (count < 1 || count > MODBUS_MAX_READ_REGISTERS) {
        code = motion::exception_code::illegal_value;
      } else {
        std::array<std::uint16_t, MODBUS_MAX_READ_REGISTERS> words{};
        code = sim.read_registers(address, count, words.data(), master);
        if (code == 0) std::copy_n(words.begin(), count, mapping->tab_registers + address);
      }
    } else if (function == 0x06) {
      const std::uint16_t value = word_at(h + 3);
      code = sim.write_registers(address, 1, &value, master);
    } else {
      const int bytes = length >= h + 6 ? query[h + 5] : 0;
      if (count < 1 || count > MODBUS_MAX_WRITE_REGISTERS || bytes != 2 * count || length < h + 6 + bytes) {
        code = motion::exception_code::illegal_value;
      } else {
        std::array<std::uint16_t, MODBUS_MAX_WRITE_REGISTERS> values{};
        for (int i = 0; i < count; ++i) values[static_cast<std::size_t>(i)] = word_at(h + 6 + 2 * i);
        code = sim.write_registers(address, count, values.data(), master);
      }
    }
    if (code != 0)
      modbus_reply_exception(ctx, query, code);
    else
      modbus_reply(ctx, query, length, mapping);
    return Outcome::done;
  }

  void log_write(const std::uint8_t* query, int length, int h, std::uint8_t function, std::uint16_t address,
                 std::uint16_t count) {
    ModbusServer::Write w;
    w.address = address;
    const int first = function == 0x06 ? h + 3 : h + 6;
    const int words = function == 0x06 ? 1 : count;
    for (int i = 0; i < words && first + 2 * i + 1 < length; ++i)
      w.values.push_back(static_cast<std::uint16_t>((query[first + 2 * i] << 8U) | query[first + 2 * i + 1]));
    const std::lock_guard lock(log_mutex);
    if (write_log.size() >= 4096) write_log.pop_front();
    write_log.push_back(std::move(w));
  }

  void serve_tcp() {
    std::array<std::uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> query{};
    while (!stop) {
      if (listen_fd < 0 && Clock::now() >= dead_until) {
        try {
          listen_tcp();
        } catch (const Error&) {
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
          continue;
        }
      }
      fd_set set;
      FD_ZERO(&set);
      int top = -1;
      if (listen_fd >= 0) {
        FD_SET(listen_fd, &set);
        top = listen_fd;
      }
      for (const int c : clients) {
        FD_SET(c, &set);
        top = std::max(top, c);
      }
      timeval tv{0, 10000};
      const int ready = select(top + 1, &set, nullptr, nullptr, &tv);
      if (ready <= 0) continue;
      if (listen_fd >= 0 && FD_ISSET(listen_fd, &set)) {
        const int c = accept(listen_fd, nullptr, nullptr);
        if (c >= 0) {
          clients.push_back(c);
          client_ids.push_back(next_client_id++);
        }
      }
      for (std::size_t i = 0; i < clients.size();) {
        const int c = clients[i];
        bool keep = true;
        if (FD_ISSET(c, &set)) {
          modbus_set_socket(ctx, c);
          master = client_ids[i];
          const int rc = modbus_receive(ctx, query.data());
          if (rc < 0) {
            keep = false;
          } else if (rc > 0 && handle(query.data(), rc) == Outcome::drop_connection) {
            // The cable is pulled: every connection drops and the port refuses until dead_until.
            for (const int other : clients) close(other);
            clients.clear();
            for (const auto id : client_ids) sim.forget(id);
            client_ids.clear();
            close(listen_fd);
            listen_fd = -1;
            break;
          }
        }
        if (keep) {
          ++i;
        } else {
          close(c);
          clients.erase(clients.begin() + static_cast<std::ptrdiff_t>(i));
          sim.forget(client_ids[i]);
          client_ids.erase(client_ids.begin() + static_cast<std::ptrdiff_t>(i));
        }
      }
    }
  }

  void serve_rtu() {
    std::array<std::uint8_t, MODBUS_RTU_MAX_ADU_LENGTH> query{};
    const int fd = modbus_get_socket(ctx);
    while (!stop) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 10) <= 0) continue;
      const int rc = modbus_receive(ctx, query.data());
      if (rc < 0)
        modbus_flush(ctx);  // a garbled or partial request: drop it as a real device would
      else if (rc > 0)
        handle(query.data(), rc);
    }
  }

  // Joins the two pty masters; server-to-client bytes pass the CRC fault.
  void run_relay() {
    std::array<std::uint8_t, 512> buffer{};
    const int a = server_end->master;
    const int b = client_end->master;
    while (!stop) {
      std::array<pollfd, 2> p{{{a, POLLIN, 0}, {b, POLLIN, 0}}};
      if (poll(p.data(), 2, 10) <= 0) continue;
      if ((p[0].revents & POLLIN) != 0) {
        const ssize_t n = read(a, buffer.data(), buffer.size());
        if (n > 0) {
          if (corrupt_replies > 0) {
            --corrupt_replies;
            buffer[static_cast<std::size_t>(n - 1)] ^= 0xA5U;
          }
          write_all(b, buffer.data(), static_cast<std::size_t>(n));
        }
      }
      if ((p[1].revents & POLLIN) != 0) {
        const ssize_t n = read(b, buffer.data(), buffer.size());
        if (n > 0) write_all(a, buffer.data(), static_cast<std::size_t>(n));
      }
      if (((p[0].revents | p[1].revents) & (POLLHUP | POLLERR)) != 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
};

ModbusServer::ModbusServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ModbusServer::~ModbusServer() = default;

std::unique_ptr<ModbusServer> ModbusServer::tcp(MotionSim& sim, std::uint16_t port, int unit) {
  auto impl = std::make_unique<Impl>(sim, unit);
  impl->ctx = modbus_new_tcp("127.0.0.1", port);
  impl->mapping = modbus_mapping_new(0, 0, motion::register_space, 0);
  if (impl->ctx == nullptr || impl->mapping == nullptr)
    throw Error(fmt::format("simulator: cannot create the Modbus TCP server: {}", modbus_strerror(errno)));
  modbus_set_slave(impl->ctx, unit);
  impl->bound_port = port;
  impl->listen_tcp();
  // Later re-listens (after a disconnect fault) use the bound port, not 0.
  modbus_free(impl->ctx);
  impl->ctx = modbus_new_tcp("127.0.0.1", impl->bound_port);
  if (impl->ctx == nullptr) throw Error("simulator: cannot create the Modbus TCP context");
  modbus_set_slave(impl->ctx, unit);
  Impl* raw = impl.get();
  impl->worker = std::thread([raw] { raw->serve_tcp(); });
  return std::unique_ptr<ModbusServer>(new ModbusServer(std::move(impl)));
}

std::unique_ptr<ModbusServer> ModbusServer::pty(MotionSim& sim, int unit, int baud, char parity) {
  auto impl = std::make_unique<Impl>(sim, unit);
  impl->rtu = true;
  impl->baud = baud;
  impl->parity = parity;
  impl->server_end = std::make_unique<Pty>();
  impl->client_end = std::make_unique<Pty>();
  impl->ctx = modbus_new_rtu(impl->server_end->path.c_str(), baud, parity, 8, 1);
  impl->mapping = modbus_mapping_new(0, 0, motion::register_space, 0);
  if (impl->ctx == nullptr || impl->mapping == nullptr)
    throw Error(fmt::format("simulator: cannot create the Modbus RTU server: {}", modbus_strerror(errno)));
  modbus_set_slave(impl->ctx, unit);
  if (modbus_connect(impl->ctx) != 0)
    throw Error(fmt::format("simulator: cannot open {}: {}", impl->server_end->path, modbus_strerror(errno)));
  Impl* raw = impl.get();
  impl->relay = std::thread([raw] { raw->run_relay(); });
  impl->worker = std::thread([raw] { raw->serve_rtu(); });
  return std::unique_ptr<ModbusServer>(new ModbusServer(std::move(impl)));
}

std::uint16_t ModbusServer::port() const { return impl_->rtu ? 0 : impl_->bound_port; }
std::string ModbusServer::client_path() const { return impl_->rtu ? impl_->client_end->path : std::string(); }
std::string ModbusServer::uri() const {
  if (impl_->rtu)
    return fmt::format("modbus-rtu://{}?baud={}&parity={}&unit={}", client_path(), impl_->baud, impl_->parity,
                       impl_->unit);
  return fmt::format("modbus-tcp://127.0.0.1:{}?unit={}", impl_->bound_port, impl_->unit);
}
std::uint64_t ModbusServer::requests() const { return impl_->request_count; }

std::vector<ModbusServer::Write> ModbusServer::writes() const {
  const std::lock_guard lock(impl_->log_mutex);
  return {impl_->write_log.begin(), impl_->write_log.end()};
}

void ModbusServer::clear_writes() {
  const std::lock_guard lock(impl_->log_mutex);
  impl_->write_log.clear();
}

}  // namespace scanmesh::sim
