// Small page actions, for every page:
// - a form that destroys something asks first: <form data-confirm="Delete ...?">. Without scripts the
//   form still works; the question is a guard against a slip of the thumb, not a permission.
// - a <button data-print> prints the page as a report (the print stylesheet in style.css).
document.addEventListener("submit", (event) => {
  const form = event.target;
  if (!(form instanceof HTMLFormElement) || !form.dataset.confirm) return;
  if (!window.confirm(form.dataset.confirm)) event.preventDefault();
});
document.addEventListener("click", (event) => {
  const button = event.target instanceof Element ? event.target.closest("button[data-print]") : null;
  if (button) window.print();
});
