// Tool contact detection's rules alone (core::ToolContact), against a robot the test plays, in virtual time.

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "ur_reverse_interface/core/driver/tool_contact.h"

using namespace ur_reverse_interface::core;
using namespace std::chrono_literals;

namespace
{
/// A robot that records what it was asked and refuses a send when told to.
class RecordingRobot : public ToolContactRobot
{
public:
  Status sendToolContactStart()
  {
    calls.push_back("START");
    return refuse_sends ? Status::failure("the script command socket is not connected") : Status::success();
  }
  Status sendToolContactEnd()
  {
    calls.push_back("END");
    return refuse_sends ? Status::failure("the script command socket is not connected") : Status::success();
  }
  void holdForToolContact(const char* reason) override
  {
    calls.push_back("hold: " + std::string(reason).substr(0, 22));
  }
  void releaseToolContactHold() override
  {
    calls.push_back("release");
  }
  std::vector<std::string> calls;
  bool refuse_sends = false;
};

/// What the driver does for a START: begin it, send it (no robot: the send fails with @p no_robot_reason), finish it.
Status startOn(ToolContact& contact, RecordingRobot* robot, const std::string& no_robot_reason = "no robot")
{
  const Status begun = contact.beginStart();
  if (!begun.ok())
  {
    return begun;
  }
  const Status sent = robot ? robot->sendToolContactStart() : Status::failure(no_robot_reason);
  contact.finishStart(sent);
  return sent;
}

/// The same for an END.
Status endOn(ToolContact& contact, RecordingRobot* robot, bool also_in_contact, ToolContact::Clock::time_point now)
{
  const Status begun = contact.beginEnd(also_in_contact);
  if (!begun.ok())
  {
    return begun;
  }
  const Status sent = robot ? robot->sendToolContactEnd() : Status::failure("no robot");
  contact.finishEnd(sent, robot, now);
  return sent;
}

class ToolContactTest : public ::testing::Test
{
protected:
  ToolContactTest()
  {
    ToolContact::Callbacks callbacks;
    callbacks.on_result = [this](ToolContactResult result, const std::string& reason) {
      results.push_back(std::string(toString(result)) + (reason.empty() ? "" : ": " + reason.substr(0, 40)));
    };
    callbacks.on_answer_due = [this](ToolContact::Clock::time_point due) { dues.push_back(due); };
    contact = std::make_unique<ToolContact>(std::chrono::milliseconds(2), 5000ms, LogHandler(), callbacks);
  }
  Status start()
  {
    return startOn(*contact, &robot);
  }
  Status end(bool also_in_contact = true)
  {
    return endOn(*contact, &robot, also_in_contact, now);
  }

  const ToolContact::Clock::time_point t0{ std::chrono::seconds(100) };
  ToolContact::Clock::time_point now = t0;
  RecordingRobot robot;
  std::vector<std::string> results;
  std::vector<ToolContact::Clock::time_point> dues;
  std::unique_ptr<ToolContact> contact;
};
}  // namespace

TEST_F(ToolContactTest, AContactHoldsMotionUntilTheDetectionIsEnded)
{
  ASSERT_TRUE(start().ok());
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
  EXPECT_EQ(results, (std::vector<std::string>{ "SUCCESS" }));
  EXPECT_FALSE(end(false).ok()) << "an action's cancel does not end a contact";
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(robot.calls, (std::vector<std::string>{ "START", "hold: the tool is in contact", "END", "release" }));
  EXPECT_TRUE(dues.empty()) << "an END in contact owes no answer";
  EXPECT_EQ(contact->counters().contacts.value(), 1u);
  EXPECT_EQ(contact->counters().refused_requests.value(), 1u);
}

TEST_F(ToolContactTest, AnEndWhileWatchingWaitsForTheRobotsAnswer)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::ENDING);
  ASSERT_EQ(dues.size(), 1u);
  EXPECT_EQ(dues[0], t0 + 5000ms);
  EXPECT_EQ(contact->answerDue(), t0 + 5000ms);
  EXPECT_FALSE(start().ok()) << "no start while the end is answered";
  contact->onResult(ToolContactResult::CANCELED, robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_FALSE(contact->answerDue());
  EXPECT_EQ(results, (std::vector<std::string>{ "CANCELED" }));
}

TEST_F(ToolContactTest, AContactJustBeforeTheEndStillHoldsMotion)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
  EXPECT_EQ(robot.calls.back(), "hold: the tool is in contact");
}

TEST_F(ToolContactTest, AnEndNotAnsweredInTimeEndsTheDetectionAndItsLateAnswerIsNotTheNextOnes)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->checkAnswer(t0 + 4999ms, &robot);
  EXPECT_EQ(contact->state(), ToolContactState::ENDING) << "not overdue yet";
  contact->checkAnswer(t0 + 5000ms, &robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0], "CANCELED: the robot did not answer the end of tool");
  EXPECT_EQ(contact->counters().ends_unconfirmed.value(), 1u);
  EXPECT_EQ(contact->counters().lost.value(), 1u);

  // A new detection; the late answer to the old END comes first and is not taken as the new one's.
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::CANCELED, robot);
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  EXPECT_EQ(results.size(), 1u);
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
}

TEST_F(ToolContactTest, ALostConnectionEndsTheDetectionWithTheReasonAndForgetsLateAnswers)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  contact->checkAnswer(t0 + 6s, &robot);  // an answer is now owed to an abandoned END
  ASSERT_TRUE(start().ok());
  contact->lost("the robot program left the script command socket", &robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(results.back(), "CANCELED: the robot program left the script comman");
  EXPECT_EQ(robot.calls.back(), "release");
  // A new connection: its first answer is the new detection's.
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
}

TEST_F(ToolContactTest, AContactThatIsLostIsNotReportedAgain)
{
  ASSERT_TRUE(start().ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  contact->lost("the driver stopped its servers", nullptr);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(results, (std::vector<std::string>{ "SUCCESS" })) << "its result was delivered";
  EXPECT_EQ(contact->counters().lost.value(), 0u);
}

TEST_F(ToolContactTest, RefusalsSayWhyAndSendNothing)
{
  EXPECT_EQ(startOn(*contact, nullptr, "the servers are stopped").reason(), "the servers are stopped");
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_FALSE(end().ok());
  EXPECT_EQ(end().reason(), "no tool contact detection to end: it is off");
  ASSERT_TRUE(start().ok());
  EXPECT_NE(start().reason().find("it is already on (WATCHING)"), std::string::npos);
  ASSERT_TRUE(end().ok());
  EXPECT_NE(end().reason().find("already ending"), std::string::npos);
  EXPECT_EQ(robot.calls, (std::vector<std::string>{ "START", "END" }));
  EXPECT_EQ(contact->counters().refused_requests.value(), 5u);
}

TEST_F(ToolContactTest, ASendThatFailsChangesNothing)
{
  robot.refuse_sends = true;
  EXPECT_FALSE(start().ok());
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  robot.refuse_sends = false;
  ASSERT_TRUE(start().ok());
  robot.refuse_sends = true;
  EXPECT_FALSE(end().ok());
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING);
  EXPECT_TRUE(dues.empty());
  EXPECT_EQ(contact->counters().refused_requests.value(), 2u);
}

TEST_F(ToolContactTest, AResultWhileNoDetectionIsOnIsCountedAndIgnored)
{
  contact->onResult(ToolContactResult::SUCCESS, robot);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_TRUE(results.empty());
  EXPECT_TRUE(robot.calls.empty());
  EXPECT_EQ(contact->counters().unexpected_results.value(), 1u);
}

TEST(ToolContact, ACb3HasNoToolContact)
{
  ToolContact contact(std::chrono::milliseconds(8), 5000ms, LogHandler(), {});
  RecordingRobot robot;
  const Status status = startOn(contact, &robot);
  EXPECT_NE(status.reason().find("needs an e-Series robot"), std::string::npos) << status.reason();
  EXPECT_TRUE(robot.calls.empty());
}

TEST_F(ToolContactTest, TheConfirmationTimeoutAppliesFromTheNextEnd)
{
  contact->setConfirmationTimeout(800ms);
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(end().ok());
  EXPECT_EQ(contact->answerDue(), t0 + 800ms);
}

TEST_F(ToolContactTest, ARequestBeingSentRefusesAnother)
{
  ASSERT_TRUE(contact->beginStart().ok());
  EXPECT_NE(contact->beginStart().reason().find("being sent"), std::string::npos);
  EXPECT_NE(contact->beginEnd(true).reason().find("being sent"), std::string::npos);
  contact->finishStart(Status::success());
  ASSERT_TRUE(contact->beginEnd(true).ok());
  EXPECT_NE(contact->beginEnd(true).reason().find("being sent"), std::string::npos);
  contact->finishEnd(Status::success(), &robot, now);
  EXPECT_EQ(contact->state(), ToolContactState::ENDING);
  EXPECT_EQ(contact->counters().refused_requests.value(), 3u);
}

TEST_F(ToolContactTest, AResultThatComesWhileItsStartIsBeingSentIsTaken)
{
  ASSERT_TRUE(contact->beginStart().ok());
  EXPECT_EQ(contact->state(), ToolContactState::WATCHING) << "on before the START goes, so a quick answer finds it";
  contact->onResult(ToolContactResult::SUCCESS, robot);
  contact->finishStart(Status::success());
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT);
  EXPECT_EQ(results, (std::vector<std::string>{ "SUCCESS" }));
  EXPECT_EQ(contact->counters().unexpected_results.value(), 0u);
}

TEST_F(ToolContactTest, ADetectionLostWhileItsStartIsBeingSentEndsWithAResultOnlyIfTheStartWent)
{
  ASSERT_TRUE(contact->beginStart().ok());
  contact->lost("the robot program left the script command socket", nullptr);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_TRUE(results.empty()) << "not yet: whether the START went is not known";
  contact->finishStart(Status::failure("the script command socket is not connected"));
  EXPECT_TRUE(results.empty()) << "the request failed: that is its one outcome";
  EXPECT_EQ(contact->counters().lost.value(), 0u);
  EXPECT_EQ(contact->counters().refused_requests.value(), 1u);

  ASSERT_TRUE(contact->beginStart().ok());
  contact->lost("the robot program left the script command socket", nullptr);
  contact->finishStart(Status::success());
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_EQ(results, (std::vector<std::string>{ "CANCELED: the robot program left the script comman" }));
  EXPECT_EQ(contact->counters().lost.value(), 1u);
  EXPECT_EQ(contact->counters().refused_requests.value(), 1u);
}

TEST_F(ToolContactTest, AnAnswerThatComesWhileTheEndIsBeingSentIsNotWaitedForAgain)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(contact->beginEnd(false).ok());
  contact->onResult(ToolContactResult::CANCELED, robot);
  contact->finishEnd(Status::success(), &robot, now);
  EXPECT_EQ(contact->state(), ToolContactState::OFF);
  EXPECT_FALSE(contact->answerDue());
  EXPECT_TRUE(dues.empty());
  EXPECT_EQ(results, (std::vector<std::string>{ "CANCELED" }));
}

TEST_F(ToolContactTest, AContactThatComesWhileAWatchsEndIsBeingSentStillHolds)
{
  ASSERT_TRUE(start().ok());
  ASSERT_TRUE(contact->beginEnd(true).ok());
  contact->onResult(ToolContactResult::SUCCESS, robot);
  contact->finishEnd(Status::success(), &robot, now);
  EXPECT_EQ(contact->state(), ToolContactState::IN_CONTACT) << "the END was for the watch, not for the contact";
  EXPECT_EQ(robot.calls.back(), "hold: the tool is in contact");
}
