#include "ur_reverse_interface/core/transport/io_thread.h"

#include <pthread.h>

#include <atomic>
#include <boost/asio.hpp>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>

namespace ur_reverse_interface
{
namespace core
{
namespace asio = boost::asio;

void nameThisThread(const std::string& name)
{
  // Linux takes at most 15 characters and a terminating NUL; a longer name is refused, not cut.
  (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

struct IoThread::State
{
  asio::io_context io;
  asio::executor_work_guard<asio::io_context::executor_type> work{ asio::make_work_guard(io) };
  std::thread thread;
  std::thread::id thread_id;
  std::atomic<bool> stopped{ false };
  LogHandler log_handler;
};

IoThread::IoThread(const std::string& name, LogHandler log_handler) : state_(std::make_unique<State>())
{
  state_->log_handler = std::move(log_handler);
  State* const state = state_.get();
  state_->thread = std::thread([state, name] {
    nameThisThread(name);
    for (;;)
    {
      try
      {
        state->io.run();
        return;
      }
      catch (const std::exception& error)
      {
        logTo(state->log_handler, LogLevel::ERROR,
              "internal error: a handler on the I/O thread threw (" + std::string(error.what()) + "); going on");
      }
      catch (...)
      {
        logTo(state->log_handler, LogLevel::ERROR, "internal error: a handler on the I/O thread threw; going on");
      }
    }
  });
  // Read by handlers only, which run after a post() that follows this.
  state_->thread_id = state_->thread.get_id();
}

IoThread::~IoThread()
{
  stop();
}

asio::io_context& IoThread::context()
{
  return state_->io;
}

bool IoThread::inThisThread() const
{
  return std::this_thread::get_id() == state_->thread_id;
}

void IoThread::runAndWait(const std::function<void()>& work)
{
  if (inThisThread() || state_->stopped.load())
  {
    work();
    return;
  }
  // A mutex and a condition variable, not a promise: ThreadSanitizer sees what they order (libstdc++'s future waits
  // on a futex it does not see, and reported the work's writes as racing with the caller's).
  std::mutex mutex;
  std::condition_variable ran;
  bool done = false;
  std::exception_ptr error;
  asio::post(state_->io, [&] {
    try
    {
      work();
    }
    catch (...)
    {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex);
    done = true;
    ran.notify_one();  // under the lock: the caller cannot return (and destroy these) before it is done
  });
  std::unique_lock<std::mutex> lock(mutex);
  ran.wait(lock, [&] { return done; });
  if (error)
  {
    std::rethrow_exception(error);
  }
}

void IoThread::post(std::function<void()> work)
{
  asio::post(state_->io, std::move(work));
}

void IoThread::stop()
{
  if (inThisThread())
  {
    throw std::logic_error("IoThread::stop() called on the I/O thread itself");
  }
  if (state_->stopped.exchange(true))
  {
    return;
  }
  state_->work.reset();
  state_->io.stop();
  state_->thread.join();
}

std::shared_ptr<IoThread> takeOrStartIoThread(std::shared_ptr<IoThread>& configured, const std::string& name,
                                              const LogHandler& log_handler)
{
  std::shared_ptr<IoThread> taken = std::move(configured);  // leaves configured empty
  return taken ? taken : std::make_shared<IoThread>(name, log_handler);
}

struct IoTimer::State
{
  State(asio::io_context& io, std::function<void()> due) : timer(io), on_due(std::move(due))
  {
  }
  asio::steady_timer timer;
  const std::function<void()> on_due;
  uint64_t arm = 0;
};

IoTimer::IoTimer(IoThread& io_thread, std::function<void()> on_due)
  : state_(std::make_shared<State>(io_thread.context(), std::move(on_due)))
{
}

IoTimer::~IoTimer()
{
  ++state_->arm;  // a completion already queued calls nothing
  state_->timer.cancel();
}

void IoTimer::armAt(Clock::time_point due)
{
  state_->timer.expires_at(due);
  const uint64_t arm = ++state_->arm;
  state_->timer.async_wait([state = state_, arm](const boost::system::error_code& ec) {
    if (!ec && arm == state->arm)
    {
      state->on_due();
    }
  });
}

void IoTimer::cancel()
{
  ++state_->arm;
  state_->timer.cancel();
}

void IoTimer::armAtOrCancel(const std::optional<Clock::time_point>& due)
{
  if (due)
  {
    armAt(*due);
  }
  else
  {
    cancel();
  }
}

IoTimer::Clock::time_point IoTimer::expiry() const
{
  return state_->timer.expiry();
}

}  // namespace core
}  // namespace ur_reverse_interface
