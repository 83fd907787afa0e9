/**
 * @file ros_log_handler.h
 * @brief The core's log lines to rosconsole, under a nodelet's name (as its NODELET_* macros log).
 */
#pragma once

#include <ros/console.h>

#include <string>

#include "ur_reverse_interface/core/logging.h"

namespace ur_reverse_interface
{
/// A LogHandler that logs to rosconsole as ROS_*_STREAM_NAMED(@p name, ...).
inline core::LogHandler rosLogHandler(std::string name)
{
  return [name = std::move(name)](core::LogLevel level, const std::string& message) {
    switch (level)
    {
      case core::LogLevel::DEBUG:
        ROS_DEBUG_STREAM_NAMED(name, message);
        break;
      case core::LogLevel::INFO:
        ROS_INFO_STREAM_NAMED(name, message);
        break;
      case core::LogLevel::WARN:
        ROS_WARN_STREAM_NAMED(name, message);
        break;
      case core::LogLevel::ERROR:
        ROS_ERROR_STREAM_NAMED(name, message);
        break;
    }
  };
}

}  // namespace ur_reverse_interface
